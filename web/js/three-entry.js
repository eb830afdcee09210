// The parts of three.js the bench page uses (tree-shaken by esbuild).
export {
  WebGLRenderer, Scene, PerspectiveCamera, Mesh, SphereGeometry, MeshPhongMaterial,
  PointLight, AmbientLight, MeshBasicMaterial, Color, NoToneMapping, SRGBColorSpace, LinearSRGBColorSpace, REVISION,
} from 'three';
