// The parts of three.js's WebGPU renderer the bench page uses (tree-shaken by esbuild).
export {
  WebGPURenderer, Scene, PerspectiveCamera, Mesh, SphereGeometry, MeshPhongMaterial,
  PointLight, AmbientLight, MeshBasicMaterial, Color, NoToneMapping, SRGBColorSpace, LinearSRGBColorSpace, REVISION,
} from 'three/webgpu';
