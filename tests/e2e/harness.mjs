// What the browser tests share: where things are (ctest sets the environment;
// the defaults suit a checkout built in ./build), the prerequisites, a peridynd
// child process on a free or given port, and a headless Chromium.
import { execFileSync, spawn } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const WEB = process.env.PERIDYN_WEB_DIR ?? join(root, 'web');
export const PROTO = process.env.PERIDYN_PROTO_DIR ?? join(root, 'proto');
export const PERIDYND = process.env.PERIDYND ?? join(process.env.PERIDYN_BUILD_DIR ?? join(root, 'build'), 'server', 'peridynd');
export const ARTIFACTS = process.env.PERIDYN_ARTIFACTS ?? join(root, 'tests', 'artifacts');
export const CHROMIUM = process.env.CHROMIUM ?? '/usr/bin/chromium';
const IN_CI = process.env.CI === 'true' || process.env.CI === '1';

// The `skip` option of a test: false, or why it cannot run. In CI a missing piece is a failure.
export function skipUnlessReady(what) {
  let missing = null;
  if (!existsSync(CHROMIUM)) missing = `chromium not found at ${CHROMIUM} (apt-get install chromium)`;
  else if (!existsSync(PERIDYND)) missing = `peridynd not built at ${PERIDYND}`;
  else if (!existsSync(join(WEB, 'node_modules', 'playwright-core'))) missing = `playwright-core not installed (cd ${WEB} && npm ci)`;
  if (missing && IN_CI) throw new Error(`${what} cannot run: ${missing}`);
  return missing ? `skipped: ${missing}` : false;
}

// Solvers at the server's own priority unless the test asks: ctest runs other tests
// beside this one at nice 0, and a niced solver would wait on them.
const niceArgs = (args) => (args.includes('--solver-nice') ? [] : ['--solver-nice', '0']);

// peridynd serving WEB from a store, with `args` beside --listen, --db and --web.
export class Peridynd {
  constructor(dbPath, args) {
    this.dbPath = dbPath;
    this.args = args;
    this.child = null;
    this.log = '';
  }

  // Resolves to the port it listens on ("127.0.0.1:0": any free one).
  start(listen) {
    return new Promise((resolvePort, reject) => {
      const child = spawn(PERIDYND, ['--listen', listen, '--db', this.dbPath, '--web', WEB, ...niceArgs(this.args), ...this.args], {
        stdio: ['ignore', 'pipe', 'pipe'],
      });
      const timer = setTimeout(() => reject(new Error(`peridynd did not start:\n${this.log}`)), 15_000);
      child.stderr.on('data', (d) => (this.log += d));
      child.stdout.on('data', (d) => {
        this.log += d;
        const m = /listening on http:\/\/[^:]+:(\d+)/.exec(String(d));
        if (m) {
          clearTimeout(timer);
          resolvePort(Number(m[1]));
        }
      });
      child.on('exit', (code) => {
        clearTimeout(timer);
        if (this.child === child) this.child = null;
        reject(new Error(`peridynd exited with ${code}:\n${this.log}`));
      });
      this.child = child;
    });
  }

  // SIGTERM, resolved once it has exited.
  stop() {
    const child = this.child;
    if (!child) return Promise.resolve();
    return new Promise((done) => {
      child.once('exit', () => done());
      child.kill('SIGTERM');
    });
  }
}

export async function launchChromium(profileDir) {
  const { chromium } = createRequire(join(WEB, 'package.json'))('playwright-core');
  const context = await chromium.launchPersistentContext(profileDir, {
    executablePath: CHROMIUM,
    headless: true,
    // --disable-gpu: no GPU rasterisation; WebGL (the 3D view) runs on SwiftShader, which
    // recent Chromium enables only when asked.
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1400, height: 1000 },
    acceptDownloads: true,
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.on('pageerror', (e) => console.error('page error:', e.message));
  return { context, page };
}

// A signed-in page on a fresh peridynd of its own: a store in a new temporary folder, a token
// for alice, one worker, Chromium with the token in its storage. `call` is the REST API as
// alice (JSON in, JSON out; a refusal fails with the server's answer) and `finished(id)`
// resolves with the job once it has succeeded (a failure fails).
export async function signedInSession(prefix) {
  const work = mkdtempSync(join(tmpdir(), prefix));
  const dbPath = join(work, 'peridyn.db');
  const token = execFileSync(PERIDYND, ['token', 'add', 'alice', '--db', dbPath], { encoding: 'utf8' }).trim().split('\n').pop().trim();
  const server = new Peridynd(dbPath, ['--workers', '1', '--threads', '1', '--progress-interval', '0.1', '--heartbeat', '2']);
  const port = await server.start('127.0.0.1:0');
  const { context, page } = await launchChromium(join(work, 'chromium-profile'));
  await page.goto(`http://127.0.0.1:${port}/`);
  await page.evaluate((t) => localStorage.setItem('peridyn.token', t), token);
  await page.reload(); // signs in with it
  await page.locator('#app').waitFor({ state: 'visible' });
  const call = async (method, path, body) => {
    const r = await fetch(`http://127.0.0.1:${port}${path}`, {
      method,
      headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json', 'Idempotency-Key': String(Math.random()) },
      body: body === undefined ? undefined : JSON.stringify(body),
    });
    const text = await r.text();
    if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${text}`);
    return JSON.parse(text);
  };
  const finished = async (id) => {
    for (;;) {
      const job = await call('GET', `/api/v1/jobs/${id}`);
      if (['succeeded', 'failed', 'cancelled'].includes(job.state)) {
        if (job.state !== 'succeeded') throw new Error(`job ${id} ${job.state}: ${job.error}`);
        return job;
      }
      // Polls the state the job's event stream also reports; the state is all this needs.
      await new Promise((done) => setTimeout(done, 200));
    }
  };
  const close = async () => {
    await context.close();
    await server.stop();
    rmSync(work, { recursive: true, force: true });
  };
  return { port, token, page, call, finished, close };
}
