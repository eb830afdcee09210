// How this project runs Debian's Chromium, in one place: through playwright-core (no browser is
// ever downloaded), with the flags each path needs. Used by the browser tests
// (tests/browser/driver.mjs) and the benchmarks (web/bench/).

import { createRequire } from 'node:module';

const require = createRequire(new URL('./package.json', import.meta.url));
export const { chromium } = require('playwright-core');

/** The browser binary: Debian's, or `SHADELAB_CHROMIUM`. */
export const executablePath = process.env.SHADELAB_CHROMIUM || '/usr/bin/chromium';

/** Headless, quiet, no first-run work and no network of its own. */
export const common = ['--headless', '--no-sandbox', '--disable-background-networking', '--disable-component-update', '--no-first-run', '--hide-scrollbars', '--mute-audio'];

/**
 * The flags of each path the playground runs on. WebGPU: SwiftShader's Vulkan device for Dawn,
 * and ANGLE on the same SwiftShader Vulkan for the compositor; without the last three flags
 * Chromium cannot share the WebGPU canvas with the compositor (no SharedImage backing for it)
 * and loses the device at the first present ("Device was destroyed"). WebGL2: no WebGPU flags,
 * so `requestAdapter()` returns null and the page falls back to WebGL2.
 */
export const flags = {
  webgpu: [...common, '--enable-unsafe-webgpu', '--use-angle=swiftshader', '--use-vulkan=swiftshader', '--enable-features=Vulkan'],
  webgl: common,
};

/** The value after `--NAME` on the command line, or `fallback`. */
export const arg = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : fallback;
};

/** The browser's version, as the benches print it beside their numbers. */
export async function browserVersion() {
  const browser = await chromium.launch({ executablePath, args: common });
  const version = browser.version();
  await browser.close();
  return version;
}
