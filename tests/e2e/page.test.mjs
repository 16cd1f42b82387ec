// The web page in a real headless Chromium against a real peridynd: a new user signs in,
// submits a study case, watches it run, reads the results, sees the server's errors next
// to the field they name, survives a server restart and cancels a job.
//
//   node --test tests/e2e/page.test.mjs
// Environment (ctest sets them; defaults suit a checkout built in ./build):
//   PERIDYND         the peridynd binary
//   PERIDYN_WEB_DIR  web/ (with node_modules from `npm ci`)
//   PERIDYN_PROTO_DIR proto/
//   PERIDYN_ARTIFACTS where screenshots go (tests/artifacts)
//   CHROMIUM         the browser (/usr/bin/chromium)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ARTIFACTS, PERIDYND, PROTO, WEB, Peridynd, launchChromium, skipUnlessReady } from './harness.mjs';

const skip = skipUnlessReady('e2e browser test');
const TIMEOUT_MS = 30_000;
let work, dbPath, port, peridynd, context, page, token;
const startServer = (listen) => peridynd.start(listen);
const stopServer = () => peridynd?.stop() ?? Promise.resolve();

const shot = (name) => page.screenshot({ path: join(ARTIFACTS, `${name}.png`), fullPage: true });
const text = (selector) => page.locator(selector).innerText();
const waitFor = (fn, arg, timeout = TIMEOUT_MS) => page.waitForFunction(fn, arg, { timeout, polling: 100 });

// Submits the form and returns the new job's id once the page has opened it. The page may
// still show an earlier job's hash, so the wait is for a hash other than the one before.
async function submitAndOpen() {
  const previous = new URL(page.url()).hash;
  await page.click('#submit');
  await page.waitForURL((url) => /#job=\d+/.test(url.hash) && url.hash !== previous);
  return Number(/job=(\d+)/.exec(page.url())[1]);
}

before(async () => {
  if (skip) return;
  // The presets the page offers come from proto/cases; refresh them in case a case changed.
  execFileSync(process.execPath, [join(WEB, 'tools', 'sync-proto.mjs')], { stdio: 'inherit' });
  mkdirSync(ARTIFACTS, { recursive: true });
  work = mkdtempSync(join(tmpdir(), 'peridyn-e2e-'));
  dbPath = join(work, 'peridyn.db');
  const out = execFileSync(PERIDYND, ['token', 'add', 'alice', '--db', dbPath], { encoding: 'utf8' });
  token = out.trim().split('\n').pop().trim();
  peridynd = new Peridynd(dbPath, ['--workers', '1', '--threads', '1', '--progress-interval', '0.1', '--heartbeat', '2']);
  port = await startServer('127.0.0.1:0');

  ({ context, page } = await launchChromium(join(work, 'chromium-profile')));
});

after(async () => {
  await context?.close();
  await stopServer();
  if (work) rmSync(work, { recursive: true, force: true });
});

test('a new user signs in with a token and sees the study cases', { skip }, async () => {
  await page.goto(`http://127.0.0.1:${port}/`);
  await page.locator('#token-panel').waitFor({ state: 'visible' });
  await shot('01-sign-in');
  await page.fill('#token-input', 'not-a-token');
  await page.click('#token-form button[type=submit]');
  await page.locator('#token-error').waitFor({ state: 'visible' });
  assert.match(await text('#token-error'), /does not recognise/);

  await page.fill('#token-input', token);
  await page.click('#token-form button[type=submit]');
  await page.locator('#app').waitFor({ state: 'visible' });
  assert.match(await text('#who'), /alice/);
  await waitFor(() => document.getElementById('connection').textContent === 'live');

  const cases = JSON.parse(readFileSync(join(WEB, 'presets', 'index.json'), 'utf8')).presets.map((p) => p.name);
  const options = await page.locator('#preset option').allInnerTexts();
  for (const name of cases) assert.ok(options.some((o) => o.startsWith(`${name} `)), `preset ${name} offered`);
  await waitFor(() => document.getElementById('case-text').value.includes('"name": "smoke"'));

  // The token stays in the browser: a reload signs in again by itself.
  await page.reload();
  await page.locator('#app').waitFor({ state: 'visible' });
  assert.match(await text('#who'), /alice/);
});

test('the smoke case runs live: progress, curve and damage grow, results download', { skip }, async () => {
  // Pulled at a tenth of the preset's speed: the preset itself runs to fracture in
  // about 0.2 s, faster than the page can be seen to change; this takes about 2 s.
  await slowSmokeCase(0.05);
  // Every change of the progress figures and of the curve, as the page shows it.
  await page.evaluate(() => {
    window.seen = [];
    const record = () =>
      window.seen.push({
        state: document.querySelector('#job-title .badge')?.textContent,
        step: document.querySelector('[data-stat="step"]')?.textContent,
        points: Number(document.getElementById('curve').dataset.points ?? 0),
      });
    new MutationObserver(record).observe(document.getElementById('job-detail'), { subtree: true, childList: true, attributes: true, characterData: true });
  });
  await page.click('#submit');
  await page.waitForURL(/#job=\d+/);
  const id = Number(/job=(\d+)/.exec(page.url())[1]);
  await page.locator(`#job-rows tr[data-job="${id}"]`).waitFor();

  let runningShot = false;
  const deadline = Date.now() + 60_000;
  for (;;) {
    const s = await page.evaluate(() => ({
      state: document.querySelector('#job-title .badge')?.textContent,
      points: Number(document.getElementById('curve').dataset.points ?? 0),
      snapshots: Number(document.getElementById('damage').dataset.snapshots ?? 0),
    }));
    if (s.state === 'running' && !runningShot && s.points > 0 && s.snapshots > 0) {
      await shot('02-running');
      runningShot = true;
    }
    if (['succeeded', 'failed', 'cancelled'].includes(s.state)) {
      assert.equal(s.state, 'succeeded', `job ${id} ended ${s.state}: ${await text('#job-error')}`);
      break;
    }
    assert.ok(Date.now() < deadline, `job ${id} did not finish in time (state ${s.state})`);
    await page.waitForTimeout(50);
  }
  const whileRunning = (await page.evaluate(() => window.seen)).filter((r) => r.state === 'running');
  const seenSteps = new Set(whileRunning.map((r) => r.step).filter((v) => v && v !== '–'));
  const seenPoints = new Set(whileRunning.map((r) => r.points).filter((n) => n > 0));
  assert.ok(seenSteps.size >= 2, `progress advanced while running (steps seen: ${[...seenSteps]})`);
  assert.ok(seenPoints.size >= 2, `the curve gained points while running (counts seen: ${[...seenPoints]})`);

  // Finished: full bar, a summary with the peak, the curve complete.
  await waitFor(() => document.querySelector('[data-summary="max_force_N"]'));
  assert.match(await text('[data-summary="max_force_N"]'), /^[-\d.e+]+ N$/);
  assert.match(await text('[data-summary="displacement_at_max_m"]'), /mm$/);
  const curve = await fetch(`http://127.0.0.1:${port}/api/v1/jobs/${id}/curve`, { headers: { Authorization: `Bearer ${token}` } }).then((r) => r.json());
  await waitFor((n) => Number(document.getElementById('curve').dataset.points) === n, curve.points.length);
  assert.ok(curve.points.length > 5);
  assert.match(await text('#job-bar-text'), /finished/);
  assert.match(await text(`#job-rows tr[data-job="${id}"]`), /succeeded/);

  // The damage picture differs between the first and the last snapshot.
  const snaps = Number(await page.getAttribute('#damage', 'data-snapshots'));
  assert.ok(snaps >= 2, `at least two snapshots (${snaps})`);
  await waitFor((last) => document.getElementById('damage').dataset.index === String(last), snaps - 1);
  const lastPicture = await page.evaluate(() => document.getElementById('damage').toDataURL());
  const lastMax = Number(await page.getAttribute('#damage', 'data-max-damage'));
  await shot('03-finished');
  await page.locator('#snapshot-slider').fill('0');
  await waitFor(() => document.getElementById('damage').dataset.index === '0');
  const firstPicture = await page.evaluate(() => document.getElementById('damage').toDataURL());
  const firstMax = Number(await page.getAttribute('#damage', 'data-max-damage'));
  assert.notEqual(firstPicture, lastPicture, 'the damage picture changes across snapshots');
  assert.ok(lastMax > firstMax, `damage grows (${firstMax} -> ${lastMax})`);
  assert.match(await text('#snapshot-label'), /^1 of \d+ · step/);

  // One layer instead of the projection through the thickness.
  const layers = await page.locator('#damage-mode option[value^="layer:"]').count();
  assert.ok(layers >= 2, `layer choices offered (${layers})`);
  await page.locator('#snapshot-slider').fill(String(snaps - 1));
  await waitFor((last) => document.getElementById('damage').dataset.index === String(last), snaps - 1);
  await page.selectOption('#damage-mode', 'layer:0');
  await page.waitForTimeout(300);
  await shot('04-layer-view');
  await page.selectOption('#damage-mode', 'max');

  // Results out: the curve as CSV and the final state as VTU.
  const [csv] = await Promise.all([page.waitForEvent('download'), page.click('[data-download="curve-csv"]')]);
  const csvText = readFileSync(await csv.path(), 'utf8');
  assert.match(csvText.split('\n')[0], /^step,time_s,stage,broken_bonds,pull_displacement_m,pull_force_N/);
  assert.equal(csvText.trim().split('\n').length, curve.points.length + 1);
  const [vtu] = await Promise.all([page.waitForEvent('download'), page.click('[data-download="final-vtu"]')]);
  assert.match(vtu.suggestedFilename(), /\.vtu$/);
  assert.match(readFileSync(await vtu.path(), 'latin1').slice(0, 200), /<VTKFile type="UnstructuredGrid"/);
});

test('the server\'s errors appear next to the path and the field they name', { skip }, async () => {
  const example = JSON.parse(readFileSync(join(PROTO, 'examples', 'invalid', 'material-E-negative.json'), 'utf8'));
  await page.selectOption('#preset', '');
  await page.fill('#case-text', JSON.stringify(example.case, null, 2));
  await page.click('#submit');
  await page.locator('#submit-errors').waitFor({ state: 'visible' });
  const items = await page.locator('#submit-error-list li').allInnerTexts();
  const hit = items.find((t) => t.includes(example.expect_error_path));
  assert.ok(hit, `an error names ${example.expect_error_path}: ${items}`);
  assert.ok(hit.includes(example.expect_message_contains), hit);
  assert.match(hit, /line \d+/);
  // The value is marked in the editor.
  assert.equal(await page.locator('#editor-backdrop mark').first().innerText(), '-1');
  await shot('05-json-errors');

  // The same error beside the field in the form view.
  await page.click('#tab-form');
  const row = page.locator(`.form-row[data-path="${example.expect_error_path}"]`);
  await row.locator('.field-error').waitFor({ state: 'visible' });
  assert.match(await row.locator('.field-error').innerText(), new RegExp(example.expect_message_contains.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')));
  await row.scrollIntoViewIfNeeded();
  await shot('06-form-errors');

  // Fixing it in the form fixes the document.
  await row.locator('input').fill('227e6');
  await row.locator('input').dispatchEvent('change');
  assert.match(await page.inputValue('#case-text'), /"E": 227000000/);
  await page.click('#tab-json');
});

test('the form offers the material model: lps adds Poisson\'s ratio and runs', { skip }, async () => {
  await page.selectOption('#preset', 'smoke.json');
  await waitFor(() => document.getElementById('case-text').value.includes('"name": "smoke"'));
  await page.click('#tab-form');
  const model = page.locator('#f_material_model');
  assert.equal(await model.inputValue(), 'pmb');
  assert.equal(await page.locator('.form-row[data-path="/material/nu"]').count(), 0, 'pmb has no nu');
  await model.selectOption('lps');
  const nu = page.locator('.form-row[data-path="/material/nu"] input');
  await nu.waitFor();
  assert.equal(await nu.inputValue(), '0.3');
  assert.equal(await page.locator('.form-row[data-path="/material/influence"] select').inputValue(), 'inverse_distance');
  await nu.fill('0.35');
  await nu.dispatchEvent('change');
  const doc = JSON.parse(await page.inputValue('#case-text'));
  assert.equal(doc.material.model, 'lps');
  assert.equal(doc.material.nu, 0.35);
  assert.equal(doc.material.influence, 'inverse_distance');
  await page.locator('.form-section[data-path="/material"]').scrollIntoViewIfNeeded();
  await shot('11-form-lps');

  // Out-of-range Poisson's ratio: the server's error sits beside the field.
  await nu.fill('0.5');
  await nu.dispatchEvent('change');
  await page.click('#submit');
  await page.locator('#submit-errors').waitFor({ state: 'visible' });
  const row = page.locator('.form-row[data-path="/material/nu"]');
  await row.locator('.field-error').waitFor({ state: 'visible' });
  assert.match(await row.locator('.field-error').innerText(), /0\.5/);

  // A valid lps case runs to the end like any other.
  await nu.fill('0.3');
  await nu.dispatchEvent('change');
  const id = await submitAndOpen();
  await waitFor((jobId) => ['succeeded', 'failed'].includes(document.querySelector(`#job-rows tr[data-job="${jobId}"] .badge`)?.textContent), id, 60_000);
  assert.match(await text(`#job-rows tr[data-job="${id}"]`), /succeeded/);

  // Back to pmb: the lps fields leave the document.
  await page.click('#tab-form');
  await page.locator('#f_material_model').selectOption('pmb');
  const back = JSON.parse(await page.inputValue('#case-text'));
  assert.equal(back.material.model, 'pmb');
  assert.ok(!('nu' in back.material) && !('influence' in back.material), JSON.stringify(back.material));
  await page.click('#tab-json');
});

// The smoke case with its grips pulled at `speed` m/s (the preset pulls at 0.5),
// edited in the form: a slower pull runs for longer.
async function slowSmokeCase(speed) {
  await page.selectOption('#preset', 'smoke.json');
  await waitFor(() => document.getElementById('case-text').value.includes('"name": "smoke"'));
  await page.click('#tab-form');
  for (const k of [0, 1]) {
    const input = page.locator(`.form-row[data-path="/stages/0/drives/${k}/velocity"] input`);
    await input.fill(String(k === 0 ? -speed : speed));
    await input.dispatchEvent('change');
  }
  await page.click('#tab-json');
  assert.ok((await page.inputValue('#case-text')).includes(`"velocity": ${speed}`));
}

test('the page rides out a server restart, then cancels the job', { skip }, async () => {
  // A slower smoke run (grips pulled at a 100th of the speed, about 20 s of work): it
  // must still be running after the restart, when it is cancelled.
  await slowSmokeCase(0.005);
  const id = await submitAndOpen();
  await waitFor(() => Number(document.getElementById('curve').dataset.points ?? 0) > 3);

  await stopServer();
  await waitFor(() => document.getElementById('connection').textContent.startsWith('reconnecting'));
  assert.ok(await page.locator('#banner').isVisible());
  await shot('07-reconnecting');

  await startServer(`127.0.0.1:${port}`);
  await waitFor(() => document.getElementById('connection').textContent === 'live', null, 30_000);
  // Re-queued by the restart and running again (attempt 2), with progress flowing.
  await waitFor(() => /attempt 2/.test(document.getElementById('job-meta').textContent));
  await waitFor(() => document.querySelector('#job-title .badge')?.textContent === 'running');
  const before = Number(await page.getAttribute('#curve', 'data-points'));
  await waitFor((n) => Number(document.getElementById('curve').dataset.points) > n + 2, before);
  assert.ok(await page.locator('#banner').isHidden());
  assert.match(await text('#job-log'), /re-queued|will run again/);
  await shot('08-recovered');

  // Cancel it from the job's page.
  await page.click('#job-cancel');
  await waitFor(() => document.querySelector('#job-title .badge')?.textContent === 'cancelled');
  await waitFor((jobId) => document.querySelector(`#job-rows tr[data-job="${jobId}"] .badge`)?.textContent === 'cancelled', id);
  assert.ok(await page.locator('#job-cancel').isHidden());
  assert.ok(await page.locator(`#job-rows tr[data-job="${id}"] [data-rerun]`).isVisible(), 're-run offered');
  await shot('09-cancelled');
});

test('a queued job is cancelled from the list', { skip }, async () => {
  // Two submissions back to back: the second waits for the single worker. At a
  // 250th of the preset's speed the first runs far longer than this test,
  // so it is still running (and the second still queued) when they are cancelled.
  await slowSmokeCase(0.002);
  const submit = async () => {
    await page.click('#submit');
    await page.waitForFunction(() => /queued/.test(document.getElementById('submit-note').textContent), null, { timeout: TIMEOUT_MS });
    const note = await text('#submit-note');
    await page.evaluate(() => (document.getElementById('submit-note').textContent = ''));
    return Number(/Job (\d+)/.exec(note)[1]);
  };
  const first = await submit();
  const second = await submit();
  const cancel = page.locator(`#job-rows tr[data-job="${second}"] [data-cancel]`);
  await cancel.click();
  await waitFor((jobId) => document.querySelector(`#job-rows tr[data-job="${jobId}"] .badge`)?.textContent === 'cancelled', second);
  await page.locator(`#job-rows tr[data-job="${first}"] [data-cancel]`).click();
  await waitFor((jobId) => document.querySelector(`#job-rows tr[data-job="${jobId}"] .badge`)?.textContent === 'cancelled', first);
  await shot('10-list-cancelled');
});
