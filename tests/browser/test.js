// The web page in a real browser: Debian's headless Chromium driven by
// playwright-core, against a running grainflow server (run.sh starts one).
//
//   node test.js http://127.0.0.1:PORT
//
// Checks, in order: the overview loads with the run form filled from
// /v1/params; the size and start parameters offer /v1/params' choices and
// the size fields that do not apply to the chosen distribution are
// disabled; a bad value comes back as a field error beside its field; a
// short run submitted through the form shows up in the jobs list and
// finishes there (live polling); its page shows the result table with
// psi_6, the flow picture (an <img> that decoded, naturalWidth > 0) and a
// snapshot player that steps to the next snapshot and colours the disks by
// psi_6 on request; a small Gamma sweep submitted through the
// sweep form finishes on its page with its table, Gamma_c and both curves.
// Then a case per view and its key control: the overview's state filter, its
// error without /v1/params, the player's Play/Pause, arrow keys and slider,
// a job's Cancel and Delete, a sweep's Cancel, the router's unknown pages,
// and the token box. No uncaught error in the page along the way. Prints
// PASS or FAIL.
'use strict';

const path = require('node:path');
const fs = require('node:fs');
const { chromium } = require('playwright-core');

const base = process.argv[2];
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
const shots = process.env.BROWSER_TEST_SCREENSHOTS || '';  // a folder for screenshots, if set
const JOB_TIMEOUT = 60_000;

let passed = 0;
let failed = 0;

function ok(what) {
  passed += 1;
  console.log(`ok ${passed} - ${what}`);
}

async function step(what, fn) {
  const started = Date.now();
  try {
    await fn();
    ok(`${what} (${((Date.now() - started) / 1000).toFixed(1)} s)`);
  } catch (err) {
    failed += 1;
    console.log(`not ok - ${what}: ${err && err.message ? err.message.split('\n')[0] : err}`);
    throw err;
  }
}

async function shot(page, name) {
  if (!shots) return;
  fs.mkdirSync(shots, { recursive: true });
  await page.screenshot({ path: path.join(shots, `${name}.png`), fullPage: true });
}

function expect(cond, message) {
  if (!cond) throw new Error(message);
}

async function main() {
  if (!base) throw new Error('usage: node test.js BASE_URL');
  const browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'],
  });
  const pageErrors = [];
  try {
    const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
    const page = await context.newPage();
    page.setDefaultTimeout(15_000);
    page.on('pageerror', (err) => pageErrors.push(err.message));
    page.on('console', (msg) => { if (msg.type() === 'error') console.log(`  page console: ${msg.text()}`); });

    await step('the overview loads with the run form filled from /v1/params', async () => {
      const res = await page.goto(`${base}/`);
      expect(res && res.ok(), `GET / answered ${res && res.status()}`);
      await page.waitForSelector('#run-form');
      await page.waitForSelector('#sweep-form');
      expect(await page.inputValue('#run-gamma') === '1.44', 'the Gamma field does not hold the default 1.44');
      expect(await page.inputValue('#run-periods_measure') === '400', 'periods_measure does not hold the default 400');
      await page.waitForSelector('#jobs-title');
    });

    await step('the size and start parameters come with their choices, and fields that do not apply are disabled', async () => {
      await page.click('#run-form details.more summary');
      const options = (sel) => page.$$eval(`${sel} option`, (os) => os.map((o) => o.value));
      const params = await page.evaluate(async () => (await (await fetch('/v1/params')).json()).params);
      for (const name of ['size_distribution', 'mass', 'initial_state']) {
        const p = params.find((x) => x.name === name);
        expect(p, `/v1/params has no ${name}`);
        const shown = await options(`#run-${name}`);
        expect(JSON.stringify(shown) === JSON.stringify(p.enum), `${name} offers ${shown}, /v1/params ${p.enum}`);
        expect(await page.inputValue(`#run-${name}`) === p.default, `${name} does not start at ${p.default}`);
      }
      const disabled = async (name) => page.isDisabled(`#run-${name}`);
      const state = async () => [await disabled('size_dispersity'), await disabled('size_ratio'), await disabled('small_fraction')];
      const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);
      expect(same(await state(), [true, true, true]), 'with mono every size field should be disabled');
      await page.selectOption('#run-size_distribution', 'uniform');
      expect(same(await state(), [false, true, true]), 'with uniform only size_dispersity applies');
      await page.selectOption('#run-size_distribution', 'bidisperse');
      expect(same(await state(), [true, false, false]), 'with bidisperse size_ratio and small_fraction apply');
      const note = await page.textContent('#run-size_dispersity-hint');
      expect(/applies with size_distribution uniform only/.test(note), `the disabled field's hint says "${note}"`);
      await page.selectOption('#run-size_distribution', 'mono');
      expect(same(await state(), [true, true, true]), 'back to mono, every size field should be disabled again');
      await page.click('#run-form details.more summary');
    });

    await step('an invalid value comes back as an error beside its field', async () => {
      await page.fill('#run-gamma', '-1');
      await page.click('#run-submit');
      const err = page.locator('#run-gamma-error');
      await err.waitFor({ state: 'visible' });
      const text = await err.textContent();
      expect(/must be/.test(text), `the gamma error says "${text}"`);
      expect(await page.getAttribute('#run-gamma', 'aria-invalid') === 'true', 'the gamma input is not marked aria-invalid');
      await page.fill('#run-gamma', '1.44');
    });

    let jobId;
    await step('a short run submitted through the form is listed and finishes', async () => {
      await page.fill('#run-periods_transient', '2');
      await page.fill('#run-periods_measure', '6');
      await page.fill('#run-snapshot_every', '2');
      await page.click('#run-submit');
      const link = page.locator('#run-form .form-status a');
      await link.waitFor();
      const href = await link.getAttribute('href');
      jobId = /#\/jobs\/([A-Za-z0-9_-]+)/.exec(href)[1];
      expect(await page.locator('#run-gamma-error').isHidden(), 'the old gamma error is still shown');
      const row = page.locator(`table.list tr[data-id="${jobId}"]`);
      await row.waitFor();
      await row.locator('.badge', { hasText: 'succeeded' }).waitFor({ timeout: JOB_TIMEOUT });
      const pct = await row.locator('progress').getAttribute('value');
      expect(pct === '100', `the finished job's progress bar shows ${pct}`);
      await shot(page, 'overview');
    });

    await step('the job page shows the result and the flow picture', async () => {
      await page.click(`table.list tr[data-id="${jobId}"] a[href^="#/jobs/"]`);
      await page.waitForURL(`**/#/jobs/${jobId}`);
      await page.locator('.title-row .badge', { hasText: 'succeeded' }).waitFor();
      await page.locator('table.kv th', { hasText: /^J$/ }).waitFor();
      await page.waitForFunction(() => {
        const img = document.getElementById('flow-picture');
        return img && img.complete && img.naturalWidth > 0;
      });
      const size = await page.evaluate(() => {
        const img = document.getElementById('flow-picture');
        return { w: img.naturalWidth, h: img.naturalHeight, shown: img.getBoundingClientRect().width };
      });
      expect(size.w > 0 && size.h > 0 && size.shown > 0, `flow picture ${JSON.stringify(size)}`);
      // The picture is the server's flow field: it has the arrows of issue 4.
      const svg = await page.evaluate(async (id) => (await fetch(`/v1/jobs/${id}/flow.svg`)).text(), jobId);
      expect(/class="arrow"/.test(svg), 'flow.svg has no arrows');
    });

    await step('the job page shows the bed\'s order psi_6', async () => {
      const row = page.locator('table.kv tr', { has: page.locator('th', { hasText: /^\|ψ₆\| settled$/ }) });
      await row.waitFor();
      const result = await page.evaluate(async (id) => (await fetch(`/v1/jobs/${id}/result`)).json(), jobId);
      const shown = (await row.locator('td.value').textContent()).trim();
      expect(Math.abs(Number(shown) - result.psi6_settled) < 1e-3, `|ψ₆| settled shows "${shown}", the result has ${result.psi6_settled}`);
      await page.locator('table.kv th', { hasText: /^\|ψ₆\| shaken$/ }).waitFor();
    });

    await step('the snapshot player steps to the next snapshot', async () => {
      const player = page.locator('#snapshot-player');
      await player.waitFor();
      await page.waitForFunction(() => {
        const img = document.getElementById('snapshot-image');
        return img && img.complete && img.naturalWidth > 0;
      });
      // The settled bed, then periods 0, 2, ..., 8 (periods_transient + periods_measure).
      const count = await page.evaluate(async (id) => (await (await fetch(`/v1/jobs/${id}/snapshots`)).json()).snapshots.length, jobId);
      expect(count === 6, `the job has ${count} snapshots, not 6`);
      const first = await page.textContent('#snapshot-caption');
      expect(/^Snapshot 1 of 6: the settled bed/.test(first), `first caption: "${first}"`);
      const firstSrc = await page.getAttribute('#snapshot-image', 'src');
      expect(await page.isDisabled('#snapshot-prev'), 'Prev is enabled at the first snapshot');
      await page.click('#snapshot-next');
      await page.waitForSelector('#snapshot-player[data-position="1"]');
      const second = await page.textContent('#snapshot-caption');
      expect(/^Snapshot 2 of 6: period 0\b/.test(second), `second caption: "${second}"`);
      const secondSrc = await page.getAttribute('#snapshot-image', 'src');
      expect(secondSrc && secondSrc !== firstSrc, 'the picture did not change');
      expect(await page.evaluate(() => document.getElementById('snapshot-image').naturalWidth) > 0, 'the second snapshot did not decode');
      await shot(page, 'job');
    });

    await step('the player colours the disks by their psi_6 on request', async () => {
      const before = await page.getAttribute('#snapshot-image', 'src');
      await page.check('#snapshot-psi6');
      await page.waitForSelector('#snapshot-player[data-colour="psi6"]');
      await page.waitForFunction((old) => {
        const img = document.getElementById('snapshot-image');
        return img.getAttribute('src') !== old && img.complete && img.naturalWidth > 0;
      }, before);
      const svg = await page.evaluate(async (id) => (await fetch(`/v1/jobs/${id}/snapshots/1.svg?color=psi6`)).text(), jobId);
      expect(/class="colorbar"/.test(svg), 'the coloured snapshot has no colour bar');
      await page.uncheck('#snapshot-psi6');
      await page.waitForSelector('#snapshot-player[data-colour="none"]');
    });

    await step('every download link of the job and of its shown snapshot answers 200', async () => {
      const hrefs = await page.$$eval('#job-downloads a, #snapshot-files a', (as) => as.map((a) => a.getAttribute('href')));
      expect(hrefs.length === 13, `${hrefs.length} download links, not 7 + 6`);
      const statuses = await page.evaluate(async (list) => Promise.all(list.map(async (u) => (await fetch(u)).status)), hrefs);
      expect(statuses.every((st) => st === 200), `statuses ${JSON.stringify(statuses)} for ${JSON.stringify(hrefs)}`);
    });

    await step('a small Gamma sweep submitted through the form finishes with its curves', async () => {
      await page.click('.crumbs a');
      await page.waitForSelector('#sweep-form');
      await page.check('#sweep-gamma-mode-list');
      await page.fill('#sweep-gamma', '0.8, 1.6');
      await page.fill('#sweep-seeds', '2');
      await page.fill('#sweep-base-periods_transient', '2');
      await page.fill('#sweep-base-periods_measure', '4');
      await page.fill('#sweep-base-snapshot_every', '0');
      await page.click('#sweep-submit');
      const link = page.locator('#sweep-form .form-status a');
      await link.waitFor();
      await link.click();
      await page.waitForURL(/#\/sweeps\//);
      await page.locator('.title-row .badge', { hasText: 'succeeded' }).waitFor({ timeout: JOB_TIMEOUT });
      await page.locator('.curve table tbody tr').nth(1).waitFor();
      const rows = await page.locator('.curve table tbody tr').count();
      expect(rows === 2, `the sweep table has ${rows} rows, not 2`);
      expect((await page.textContent('.curve .gamma-c')).length > 0, 'no Gamma_c line');
      await page.waitForFunction(() => ['sweep-J', 'sweep-R'].every((id) => {
        const img = document.getElementById(id);
        return img && img.complete && img.naturalWidth > 0;
      }));
      const hrefs = await page.$$eval('#sweep-downloads a', (as) => as.map((a) => a.getAttribute('href')));
      const statuses = await page.evaluate(async (list) => Promise.all(list.map(async (u) => (await fetch(u)).status)), hrefs);
      expect(hrefs.length === 4 && statuses.every((st) => st === 200), `sweep downloads ${JSON.stringify(hrefs)}: ${JSON.stringify(statuses)}`);
      await shot(page, 'sweep');
    });

    // A case per view (views/overview.js, job.js, sweep.js, player.js, the
    // router and token box of app.js): each renders, and its key control works.
    const sweepId = /#\/sweeps\/([A-Za-z0-9_-]+)/.exec(page.url())[1];
    const submit = (path, body) => page.evaluate(async ([p, b]) => {
      const res = await fetch(p, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(b) });
      return (await res.json()).id;
    }, [path, body]);
    const longRun = { periods_transient: 10, periods_measure: 20000, snapshot_every: 0 };

    await step('overview: the state filter lists the jobs of that state only', async () => {
      await page.goto(`${base}/#/`);
      const row = page.locator(`table.list tr[data-id="${jobId}"]`);
      await row.waitFor();
      await page.locator(`table.list tr[data-id="${sweepId}"] .badge`, { hasText: 'succeeded' }).waitFor();
      await page.selectOption('#jobs-state-filter', 'failed');
      await row.waitFor({ state: 'detached' });
      await page.locator('table.list tr.empty').first().waitFor();
      await page.selectOption('#jobs-state-filter', 'succeeded');
      await row.waitFor();
      await page.selectOption('#jobs-state-filter', '');
    });

    await step('overview: without /v1/params the forms say why, and Try again brings them', async () => {
      const other = await context.newPage();
      other.on('pageerror', (err) => pageErrors.push(err.message));
      try {
        await other.route('**/v1/params', (r) => r.fulfill({
          status: 503, contentType: 'application/problem+json',
          body: JSON.stringify({ status: 503, title: 'Service unavailable', detail: 'the test keeps the table back' }),
        }));
        await other.goto(`${base}/#/new-run`);
        const box = other.locator('#params-error');
        await box.waitFor();
        const text = await box.textContent();
        expect(/\/v1\/params/.test(text) && /the test keeps the table back/.test(text), `the error says "${text}"`);
        expect(await other.locator('#run-form').count() === 0, 'a run form without the parameter table');
        await other.unroute('**/v1/params');
        await other.click('#params-retry');
        await other.waitForSelector('#run-form');
        expect(await other.inputValue('#run-gamma') === '1.44', 'the Gamma field does not hold the default 1.44 after Try again');
        expect(await other.locator('#params-error').count() === 0, 'the error stays after the table came');
      } finally {
        await other.close();
      }
    });

    await step('job page: the snapshot player plays, pauses, and follows the arrow keys and the slider', async () => {
      await page.goto(`${base}/#/jobs/${jobId}`);
      const player = page.locator('#snapshot-player');
      await page.waitForSelector('#snapshot-player[data-position="0"]');
      await page.focus('#snapshot-next');
      await page.keyboard.press('ArrowRight');
      await page.waitForSelector('#snapshot-player[data-position="1"]');
      await page.keyboard.press('ArrowLeft');
      await page.waitForSelector('#snapshot-player[data-position="0"]');
      await page.$eval('#snapshot-position', (el) => { el.value = '4'; el.dispatchEvent(new Event('input')); });
      await page.waitForSelector('#snapshot-player[data-position="4"]');
      expect(/^Snapshot 5 of 6: period 6\b/.test(await page.textContent('#snapshot-caption')), 'the slider did not show snapshot 5');
      await page.click('#snapshot-play');
      expect(await page.getAttribute('#snapshot-play', 'aria-pressed') === 'true', 'Play is not pressed');
      await page.waitForSelector('#snapshot-player[data-position="5"]');
      await page.waitForSelector('#snapshot-player[data-position="0"]');  // it wraps around
      await page.click('#snapshot-play');
      expect(await page.getAttribute('#snapshot-play', 'aria-pressed') === 'false', 'Pause did not release Play');
      await page.waitForTimeout(500);  // a frame on its way when Pause came is still shown
      const paused = await player.getAttribute('data-position');
      await page.waitForTimeout(1200);  // more than two frames of playing (450 ms each)
      expect(await player.getAttribute('data-position') === paused, 'the player moved while paused');
    });

    await step('job page: Cancel stops a running job and Delete removes it', async () => {
      const id = await submit('/v1/jobs', longRun);
      await page.goto(`${base}/#/jobs/${id}`);
      await page.locator('.title-row .badge', { hasText: /queued|running/ }).waitFor();
      expect(await page.isVisible('#job-cancel'), 'Cancel is not offered for an active job');
      expect(await page.isHidden('#job-delete'), 'Delete is offered for an active job');
      await page.click('#job-cancel');
      await page.locator('.title-row .badge', { hasText: 'cancelled' }).waitFor({ timeout: JOB_TIMEOUT });
      await page.locator('.message', { hasText: 'The job was cancelled' }).waitFor();
      expect(await page.isHidden('#job-cancel'), 'Cancel is still offered for a cancelled job');
      page.once('dialog', (dialog) => dialog.accept());
      await page.click('#job-delete');
      await page.waitForURL(/#\/$/);
      await page.waitForSelector(`table.list tr[data-id="${jobId}"]`);
      expect(await page.locator(`table.list tr[data-id="${id}"]`).count() === 0, 'the deleted job is still listed');
      const status = await page.evaluate(async (j) => (await fetch(`/v1/jobs/${j}`)).status, id);
      expect(status === 404, `the deleted job answers ${status}`);
    });

    await step('sweep page: Cancel ends a running sweep', async () => {
      const id = await submit('/v1/sweeps', { gamma: [1.0, 1.2], seeds: 1, base: longRun });
      await page.goto(`${base}/#/sweeps/${id}`);
      await page.locator('.title-row .badge', { hasText: /queued|running/ }).waitFor();
      expect(await page.isVisible('#sweep-cancel'), 'Cancel is not offered for an active sweep');
      await page.click('#sweep-cancel');
      await page.locator('.title-row .badge', { hasText: 'cancelled' }).waitFor({ timeout: JOB_TIMEOUT });
      expect(await page.isHidden('#sweep-cancel'), 'Cancel is still offered for a cancelled sweep');
      expect(/Γ 1 to 1.2|Γ 1, 1.2/.test(await page.textContent('.status-panel .meta')), 'the grid is not shown');
    });

    await step('router: an unknown page, job or sweep says so', async () => {
      await page.goto(`${base}/#/nowhere`);
      await page.locator('#view h1', { hasText: 'Not found' }).waitFor();
      await page.goto(`${base}/#/jobs/no-such-job`);
      await page.locator('#view h1', { hasText: 'No such job' }).waitFor();
      await page.goto(`${base}/#/sweeps/no-such-sweep`);
      await page.locator('#view h1', { hasText: 'No such sweep' }).waitFor();
      await page.click('.site-header nav a[href="#/new-sweep"]');
      await page.waitForSelector('#sweep-form');
      expect(await page.getAttribute('.site-header nav a[href="#/new-sweep"]', 'aria-current') === 'page', 'the nav link is not current');
    });

    await step('token box: a saved token goes with every request, and Clear takes it off', async () => {
      await page.click('#token-box summary');
      await page.fill('#token-input', 'a-test-token');
      const carried = page.waitForRequest((r) => r.url().includes('/v1/') && r.headers().authorization === 'Bearer a-test-token');
      await page.click('#token-form button[type="submit"]');
      await carried;
      expect(await page.textContent('#token-box summary') === 'Access token (set)', 'the box does not say a token is set');
      const bare = page.waitForRequest((r) => r.url().includes('/v1/') && !r.headers().authorization);
      await page.click('#token-clear');
      await bare;
      expect(await page.textContent('#token-box summary') === 'Access token', 'the box still says a token is set');
    });

    await step('an onset study page shows its points with error bars and the band of each round', async () => {
      const body = { base: { periods_transient: 2, periods_measure: 20, snapshot_every: 0 }, gamma: { from: 1.0, to: 2.5, points: 3 },
        seeds: 1, runs_per_round: 1, tolerance: 0.1, budget: { max_runs: 5 } };
      const id = await page.evaluate(async (b) => {
        const r = await fetch('/v1/onsets', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(b) });
        return (await r.json()).id;
      }, body);
      await page.goto(`${base}/#/onsets/${id}`);
      await page.locator('.onset-summary li', { hasText: 'State: succeeded' }).waitFor({ timeout: JOB_TIMEOUT });
      const study = await page.evaluate(async (i) => (await fetch(`/v1/onsets/${i}`)).json(), id);
      const points = await page.locator('.onset-chart .point').count();
      const bands = await page.locator('.onset-chart .band').count();
      const found = study.history.filter((r) => r.gamma_c && r.gamma_c.found).length;
      expect(points === study.points.length, `${points} points drawn for ${study.points.length}`);
      expect(bands === found, `${bands} bands drawn for ${found} rounds with a Gamma_c`);
      expect(await page.locator('.onset-rounds tbody tr').count() === study.history.length, 'one table row per round');
      await shot(page, 'onset');
    });

    await step('the overview lists onset studies, and its form marks a bad field and starts a study', async () => {
      await page.goto(`${base}/#/`);
      await page.locator('section[aria-labelledby="onsets-title"] tbody a[href^="#/onsets/"]').first().waitFor();
      await page.waitForSelector('#onset-form');
      await page.fill('#onset-tolerance', '5');
      await page.click('#onset-submit');
      const err = page.locator('#onset-tolerance-error');
      await err.waitFor({ state: 'visible' });
      expect(/must be a number from/.test(await err.textContent()), 'the tolerance error does not give the range');
      await page.fill('#onset-tolerance', '0.1');
      await page.fill('#onset-gamma-to', '2.5');
      await page.fill('#onset-gamma-points', '3');
      await page.fill('#onset-seeds', '1');
      await page.fill('#onset-budget-max_runs', '4');
      await page.fill('#onset-base-periods_transient', '2');
      await page.fill('#onset-base-periods_measure', '20');
      await page.fill('#onset-base-snapshot_every', '0');
      await page.click('#onset-submit');
      const link = page.locator('#onset-form .form-status a');
      await link.waitFor();
      const id = (await link.getAttribute('href')).split('/').pop();
      await page.locator(`section[aria-labelledby="onsets-title"] tr[data-id="${id}"]`).waitFor();
    });

    expect(pageErrors.length === 0, `errors in the page: ${pageErrors.join('; ')}`);
    ok('no uncaught error in the page');
  } finally {
    await browser.close();
  }
}

main().then(() => {
  console.log(`browser: ${passed} passed, ${failed} failed`);
  console.log('PASS');
}, (err) => {
  if (!failed) console.log(`not ok - ${err && err.message ? err.message : err}`);
  console.log(`browser: ${passed} passed, ${Math.max(1, failed)} failed`);
  console.log('FAIL');
  process.exit(1);
});
