// The web page in a real browser: Debian's headless Chromium driven by
// playwright-core, against a running grainflow server (run.sh starts one).
//
//   node test.js http://127.0.0.1:PORT
//
// Checks, in order: the overview loads with the run form filled from
// /v1/params; a bad value comes back as a field error beside its field; a
// short run submitted through the form shows up in the jobs list and
// finishes there (live polling); its page shows the result table, the flow
// picture (an <img> that decoded, naturalWidth > 0) and a snapshot player
// that steps to the next snapshot; a small Gamma sweep submitted through the
// sweep form finishes on its page with its table, Gamma_c and both curves.
// No uncaught error in the page along the way. Prints PASS or FAIL.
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

    await step('every download link of the job and of its shown snapshot answers 200', async () => {
      const hrefs = await page.$$eval('#job-downloads a, #snapshot-files a', (as) => as.map((a) => a.getAttribute('href')));
      expect(hrefs.length === 12, `${hrefs.length} download links, not 7 + 5`);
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
