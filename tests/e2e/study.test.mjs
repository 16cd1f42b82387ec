// The page's study view in a real headless Chromium against a real peridynd: a sweep
// of the smoke case fills its table and its overlaid curves in as members finish and
// its downloads are the server's files; a study is cancelled from the page; the view
// rides out a server restart mid-study and shows the study finished.
//
//   node --test tests/e2e/study.test.mjs
// Environment as for page.test.mjs (PERIDYND, PERIDYN_WEB_DIR, PERIDYN_PROTO_DIR,
// PERIDYN_ARTIFACTS, CHROMIUM).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ARTIFACTS, PERIDYND, PROTO, WEB, Peridynd, launchChromium, skipUnlessReady } from './harness.mjs';

const skip = skipUnlessReady('e2e study test');
const TIMEOUT_MS = 120_000; // a shared machine runs the members several times slower
let work, dbPath, port, peridynd, context, page, token;
const startServer = (listen) => peridynd.start(listen);
const stopServer = () => peridynd?.stop() ?? Promise.resolve();

const shot = (name) => page.screenshot({ path: join(ARTIFACTS, `${name}.png`), fullPage: true });
const waitFor = (fn, arg, timeout = TIMEOUT_MS) => page.waitForFunction(fn, arg, { timeout, polling: 100 });
const smoke = () => JSON.parse(readFileSync(join(PROTO, 'cases', 'smoke.json'), 'utf8'));

async function call(method, path, body) {
  const r = await fetch(`http://127.0.0.1:${port}${path}`, {
    method,
    headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  return { status: r.status, text: await r.text() };
}

// A sweep of the smoke case over E and the right grip's speed (slower grips run longer).
async function submitSweep(speeds, moduli = [2.27e8]) {
  const r = await call('POST', '/api/v1/studies', {
    base_case: smoke(),
    sweep: [
      { path: '/material/E', values: moduli },
      { path: '/stages/0/drives/1/velocity', values: speeds },
    ],
  });
  assert.equal(r.status, 202, r.text);
  return JSON.parse(r.text).id;
}

async function openStudy(id, members) {
  await page.goto(`http://127.0.0.1:${port}/#study=${id}`);
  await page.locator('#study-card').waitFor({ state: 'visible' });
  await waitFor((n) => document.querySelectorAll('#study-card [data-member]').length === n, members);
}

before(async () => {
  if (skip) return;
  mkdirSync(ARTIFACTS, { recursive: true });
  work = mkdtempSync(join(tmpdir(), 'peridyn-e2e-study-'));
  dbPath = join(work, 'peridyn.db');
  const out = execFileSync(PERIDYND, ['token', 'add', 'alice', '--db', dbPath], { encoding: 'utf8' });
  token = out.trim().split('\n').pop().trim();
  peridynd = new Peridynd(dbPath, ['--workers', '2', '--threads', '1', '--progress-interval', '0.1', '--heartbeat', '2']);
  port = await startServer('127.0.0.1:0');
  ({ context, page } = await launchChromium(join(work, 'chromium-profile')));
  await page.goto(`http://127.0.0.1:${port}/`);
  await page.locator('#token-panel').waitFor({ state: 'visible' });
  await page.fill('#token-input', token);
  await page.click('#token-form button[type=submit]');
  await page.locator('#app').waitFor({ state: 'visible' });
});

after(async () => {
  await context?.close();
  await stopServer();
  if (work) rmSync(work, { recursive: true, force: true });
});

test('a sweep of the smoke case fills its table and curves in, and its downloads are the server\'s', { skip }, async () => {
  const id = await submitSweep([0.05, 0.04], [2.27e8, 3.0e8]);
  await openStudy(id, 4);
  // Every change of the table's finished-row count, as the page shows it.
  await page.evaluate(() => {
    window.rowsSeen = new Set();
    const record = () => {
      const t = document.querySelector('#study-card [data-table="sweep"]');
      if (t) window.rowsSeen.add(Number(t.dataset.rows));
    };
    record();
    new MutationObserver(record).observe(document.querySelector('[data-study="tables"]'), { subtree: true, childList: true, attributes: true });
  });
  await waitFor(() => document.querySelector('#study-card [data-member][data-state="running"]'));
  await shot('s01-study-running');
  await waitFor(() => document.getElementById('study-card').dataset.state === 'succeeded');
  await waitFor(() => document.querySelector('#study-card [data-table="sweep"]')?.dataset.rows === '4');
  await waitFor(() => document.querySelector('[data-study="curves"]').dataset.series === '4');
  const seen = await page.evaluate(() => [...window.rowsSeen]);
  assert.ok(seen.some((n) => n > 0 && n < 4), `the table filled in row by row (finished rows seen: ${seen})`);
  assert.equal(await page.getAttribute('#study-card [data-table="sweep"]', 'data-pending'), '0');
  // One legend entry per member, naming its swept values.
  const legend = await page.locator('[data-study="curves"] .u-legend').innerText();
  assert.match(legend, /\/stages\/0\/drives\/1\/velocity = 0\.04/);
  assert.match(legend, /\/material\/E = 300000000/);
  await shot('s02-study-finished');

  const [csv] = await Promise.all([page.waitForEvent('download'), page.click('[data-study="downloads"] button[data-name="sweep.csv"]')]);
  const served = await call('GET', `/api/v1/studies/${id}/tables/sweep?format=csv`);
  assert.equal(readFileSync(await csv.path(), 'utf8'), served.text);
  assert.equal(served.text.trim().split('\n').length, 5);
  const [report] = await Promise.all([page.waitForEvent('download'), page.click('[data-study="downloads"] button[data-name$="report.md"]')]);
  assert.match(readFileSync(await report.path(), 'utf8'), /4 of 4 finished/);
  // The study is listed, finished.
  await waitFor((sid) => /succeeded/.test(document.querySelector(`#study-rows tr[data-study-id="${sid}"]`)?.textContent ?? ''), id);
});

test('a study is cancelled from the page', { skip }, async () => {
  const id = await submitSweep([0.002, 0.0021, 0.0022]); // each far longer than this test
  await openStudy(id, 3);
  await waitFor(() => document.querySelector('#study-card [data-member][data-state="running"]'));
  await page.click('[data-study="cancel"]');
  await waitFor(() => document.getElementById('study-card').dataset.state === 'cancelled');
  const states = await page.locator('#study-card [data-member]').evaluateAll((rows) => rows.map((r) => r.dataset.state));
  assert.deepEqual(states, ['cancelled', 'cancelled', 'cancelled']);
  assert.ok(await page.locator('[data-study="cancel"]').isHidden());
  await shot('s03-study-cancelled');
});

test('the study view rides out a server restart mid-study', { skip }, async () => {
  const id = await submitSweep([0.05, 0.04]);
  await openStudy(id, 2);
  await waitFor(() => document.querySelector('#study-card [data-member][data-state="running"]'));
  await stopServer();
  await waitFor(() => document.getElementById('connection').textContent.startsWith('reconnecting'));
  await startServer(`127.0.0.1:${port}`);
  await waitFor(() => document.getElementById('study-card').dataset.state === 'succeeded', null, 120_000);
  await waitFor(() => document.querySelector('#study-card [data-table="sweep"]')?.dataset.rows === '2');
  await waitFor(() => document.querySelector('[data-study="curves"]').dataset.series === '2');
  const attempts = await call('GET', '/api/v1/jobs?limit=2');
  assert.ok(JSON.parse(attempts.text).items.some((j) => j.attempt === 2), 'a member ran again after the restart');
  await shot('s04-study-after-restart');
});
