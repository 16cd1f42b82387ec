// Frame rate of the 3D view on a synthetic body in headless Chromium with GPU rasterisation
// off (WebGL on SwiftShader, as the browser tests run it).
//
//   node web/tools/bench-view3d.mjs [particles=1000000] [frames=20]
//
// Serves web/ on a free loopback port, builds a lattice block of about `particles` points
// with a crack-like damage band and a smooth displacement field, then times frames drawn
// as the view draws them at rest (every particle) and while the camera moves (every k-th),
// each frame finished (a pixel read back) before the clock stops, and a snapshot change
// (new damage and displacement written into the buffers).
import { createServer } from 'node:http';
import { readFile } from 'node:fs/promises';
import { createRequire } from 'node:module';
import { dirname, extname, join, normalize } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const particles = Number(process.argv[2] ?? 1_000_000);
const frames = Number(process.argv[3] ?? 20);
const types = { '.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css' };

const server = createServer(async (req, res) => {
  const path = normalize(decodeURIComponent(new URL(req.url, 'http://x').pathname)).replace(/^(\.\.[/\\])+/, '');
  try {
    const body = path === '/' ? '<!doctype html><script type="importmap">{"imports":{"three":"./node_modules/three/build/three.module.js","three/addons/":"./node_modules/three/examples/jsm/"}}</script><div id="host" style="width:800px;height:500px"></div>' : await readFile(join(web, path));
    res.writeHead(200, { 'Content-Type': types[extname(path)] ?? 'text/html' });
    res.end(body);
  } catch {
    res.writeHead(404);
    res.end();
  }
});
await new Promise((done) => server.listen(0, '127.0.0.1', done));
const port = server.address().port;

const { chromium } = createRequire(join(web, 'package.json'))('playwright-core');
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const page = await browser.newPage({ viewport: { width: 1000, height: 700 } });
await page.goto(`http://127.0.0.1:${port}/`);
const result = await page.evaluate(
  async ([target, frameCount]) => {
    const { View3D } = await import('./view3d.js');
    const view = new View3D(document.getElementById('host'));
    // A block nx x ny x nz with spacing 1 mm, nz = 10 layers.
    const nz = 10;
    const nx = Math.round(Math.sqrt((target / nz) * 1.6)), ny = Math.round(target / nz / nx);
    const n = nx * ny * nz, h = 1e-3;
    const xyz = new Float64Array(3 * n);
    const damage = new Float32Array(n), u = new Float32Array(3 * n);
    let p = 0;
    for (let k = 0; k < nz; ++k)
      for (let j = 0; j < ny; ++j)
        for (let i = 0; i < nx; ++i, ++p) {
          xyz.set([i * h, j * h, k * h], 3 * p);
          damage[p] = Math.abs(i - nx / 2) < 2 && j > ny / 3 ? 0.45 : 0.02;
          u[3 * p] = (i < nx / 2 ? -1 : 1) * 1e-4;
          u[3 * p + 2] = 2e-3 * Math.sin((Math.PI * i) / nx);
        }
    let t = performance.now();
    view.setBody(xyz, h, []);
    const setBodyMs = performance.now() - t;
    t = performance.now();
    view.setState(damage, u);
    const snapshotMs = performance.now() - t;
    view.view('iso');
    const gl = view.renderer.getContext();
    const pixel = new Uint8Array(4);
    const turn = () => {
      view.camera.position.sub(view.controls.target).applyAxisAngle(view.camera.up, 0.02).add(view.controls.target);
      view.camera.lookAt(view.controls.target);
    };
    // At rest: every particle, each frame finished before the next.
    view.render();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
    let start = performance.now();
    for (let f = 0; f < frameCount; ++f) {
      turn();
      view.render();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
    }
    const rest = { fps: (1000 * frameCount) / (performance.now() - start), drawn: Number(view.host.dataset.drawn) };
    // Moving: as a drag does it, a frame asked for as soon as the last one is drawn, the
    // share drawn adapting as it goes; timed after it has settled.
    view.moving = true;
    const dragFrames = async (count) => {
      for (let f = 0; f < count; ++f) {
        const before = view.frames;
        turn();
        view.requestRender();
        while (view.frames === before) await new Promise((r) => requestAnimationFrame(r));
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
      }
    };
    await dragFrames(3 * frameCount);
    start = performance.now();
    await dragFrames(frameCount);
    const moving = { fps: (1000 * frameCount) / (performance.now() - start), drawn: Number(view.host.dataset.drawn) };
    view.moving = false;
    return { n, k: view.k, setBodyMs, snapshotMs, rest, moving, renderer: gl.getParameter(gl.RENDERER) };
  },
  [particles, frames],
);
console.log(`renderer: ${result.renderer}`);
console.log(`body: ${result.n.toLocaleString('en-US')} particles; while moving one in ${result.k}`);
console.log(`setBody ${result.setBodyMs.toFixed(0)} ms, one snapshot ${result.snapshotMs.toFixed(0)} ms`);
console.log(`at rest: ${result.rest.drawn.toLocaleString('en-US')} points, ${result.rest.fps.toFixed(1)} frames/s`);
console.log(`moving:  ${result.moving.drawn.toLocaleString('en-US')} points, ${result.moving.fps.toFixed(1)} frames/s`);
await browser.close();
server.close();
