// The web page (server/web/) in headless Chromium through playwright-core: a real haze-server
// with a token, the token dialog, upload and the sha256 skip, render, orbit (the second
// preset frame's light map is a cache hit), a field error, a refused upload, delete.
//   node test_page.mjs SERVER_BINARY SOURCE_DIR OUTPUT_DIR   (run by tests/test_web.sh)
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { randomBytes } from 'node:crypto';
import { chromium } from 'playwright-core';

const [serverBinary, sourceDir, outputDir] = process.argv.slice(2);
const data = (name) => join(sourceDir, 'tests/data', name);
const token = randomBytes(12).toString('hex');
const dataDir = mkdtempSync(join(tmpdir(), 'haze-web-'));
let server = null;
let browser = null;
let serverLog = '';
let passed = 0;
let failed = 0;

function check(ok, what, detail = '') {
  if (ok) passed++;
  else failed++;
  console.log(`${ok ? 'ok' : 'FAILED'}: ${what}${detail ? ` (${detail})` : ''}`);
}

async function cleanup() {
  await browser?.close().catch(() => {});
  if (server && server.exitCode === null) server.kill('SIGTERM');
  rmSync(dataDir, { recursive: true, force: true });
}
const watchdog = setTimeout(async () => {
  console.log('FAILED: the test ran over 300 s');
  await cleanup();
  process.exit(1);
}, 300_000);

function startServer() {
  server = spawn(serverBinary, ['--port', '0', '--data-dir', dataDir, '--token', token], { stdio: ['ignore', 'ignore', 'pipe'] });
  return new Promise((resolve, reject) => {
    server.stderr.on('data', (chunk) => {
      serverLog += chunk;
      const m = serverLog.match(/listening on (http:\/\/127\.0\.0\.1:\d+)/);
      if (m) resolve(m[1]);
    });
    server.on('exit', (code) => reject(new Error(`haze-server exited (${code}): ${serverLog}`)));
    setTimeout(() => reject(new Error(`haze-server did not start: ${serverLog}`)), 30_000);
  });
}

async function main() {
  const base = await startServer();
  browser = await chromium.launch({ executablePath: '/usr/bin/chromium', headless: true, args: ['--no-sandbox'] });
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  page.setDefaultTimeout(90_000);
  const problems = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    // The browser logs each refused request (401, 404, 415, 400) as a resource error: expected.
    if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) problems.push(`console: ${m.text()}`);
  });
  const requests = [];
  page.on('request', (r) => requests.push({ method: r.method(), url: r.url(), auth: r.headers().authorization ?? '' }));
  const frames = () => page.evaluate(() => Number(document.body.dataset.frames ?? 0));
  const waitFrame = (after, quality) => page.waitForFunction(
    ([n, q]) => Number(document.body.dataset.frames ?? 0) > n && (!q || document.body.dataset.frameQuality === q),
    [after, quality]);
  const text = (selector) => page.locator(selector).innerText();
  const shot = (name) => page.screenshot({ path: join(outputDir, `web-${name}.png`), fullPage: true });

  // The page and its assets load without the token; the first API call asks for it.
  const index = await page.goto(`${base}/`);
  check(index.status() === 200, 'GET / without a token is 200');
  await page.waitForSelector('#token-dialog[open]');
  check(true, 'a 401 opens the token dialog');
  await page.fill('#token-dialog input[name=token]', token);
  await page.click('#token-dialog button[value=ok]');
  await page.waitForFunction(() => !document.getElementById('token-dialog').open);
  check(await page.evaluate(() => sessionStorage.getItem('haze.token')) !== null, 'the token is kept in sessionStorage');

  // Upload and render.
  await page.setInputFiles('#file', data('Autodesk_arnold-usd_torus01.vdb'));
  await waitFrame(0, 'preview');
  const status = await page.evaluate(() => document.body.dataset.upload);
  check(status.endsWith('uploaded'), 'the torus is uploaded', status);
  const size = await page.evaluate(() => [document.getElementById('view').naturalWidth, document.getElementById('view').naturalHeight]);
  check(size[0] === 480 && size[1] === 320, 'the image is shown at the scene size', size.join('x'));
  check(await text('#cache') === 'miss', 'the first render builds its light map', await text('#cache'));
  const bars = await page.locator('#timing .bar').count();
  check(bars >= 3, 'Server-Timing passes are drawn', `${bars} bars`);
  check((await page.locator('#volumes tbody tr').count()) === 1, 'the list shows the stored volume');
  await shot('render');

  // The same file again: found by its sha256, not uploaded.
  const posts = () => requests.filter((r) => r.method === 'POST' && r.url.endsWith('/v1/volumes')).length;
  const postsBefore = posts();
  let n = await frames();
  await page.setInputFiles('#file', data('Autodesk_arnold-usd_torus01.vdb'));
  await waitFrame(n, 'preview');
  check(posts() === postsBefore && (await page.evaluate(() => document.body.dataset.upload)).includes('already stored'),
    'a file the server has is not uploaded again');

  // Orbit: drafts while dragging, the preset on release, whose light map is cached.
  const sceneBefore = JSON.parse(await page.locator("#scene-json").textContent());
  const box = await page.locator('#view').boundingBox();
  n = await frames();
  const started = Date.now();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  for (let i = 1; i <= 10; i++) {
    await page.mouse.move(box.x + box.width / 2 + 12 * i, box.y + box.height / 2 + 3 * i);
    await page.waitForTimeout(60);
  }
  await page.mouse.up();
  await waitFrame(n, 'preview');
  const sceneAfter = JSON.parse(await page.locator("#scene-json").textContent());
  check(JSON.stringify(sceneAfter.camera.position) !== JSON.stringify(sceneBefore.camera.position), 'the drag moved the camera',
    JSON.stringify(sceneAfter.camera.position));
  check(await text('#cache') === 'hit', 'the frame after the orbit is an AFM cache hit', await text('#cache'));
  const drafts = requests.filter((r) => r.url.includes('/render')).length;
  console.log(`orbit: ${await frames() - n} frames shown, ${drafts} render requests so far, ${Date.now() - started} ms to the preset frame`);
  await shot('orbit');

  // A wheel zoom ends on the preset too.
  n = await frames();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.wheel(0, 300);
  await waitFrame(n, 'preview');
  check(true, 'a wheel zoom renders');

  // dual needs no map.
  n = await frames();
  await page.selectOption('select[name=method]', 'dual');
  await waitFrame(n);
  check(await text('#cache') === 'none', 'dual reports no AFM cache', await text('#cache'));
  await page.selectOption('select[name=method]', 'afm');
  await waitFrame(n + 1);

  // Emission from the volume's emission_grids.
  check(await page.locator('#emission').isVisible(), 'emission controls are shown for a volume with emission grids');
  n = await frames();
  await page.check('input[name=emission_on]');
  await waitFrame(n);
  const emitted = JSON.parse(await page.locator('#scene-json').textContent()).emission;
  check(emitted?.grid === 'voxel_fog_density' && emitted.mode === 'color', 'the render carries the emission', JSON.stringify(emitted));
  await shot('emission');
  n = await frames();
  await page.uncheck('input[name=emission_on]');
  await waitFrame(n);

  // An invalid field: the server's message next to the control its `field` names.
  await page.fill('input[name=width]', '9000');
  await page.press('input[name=width]', 'Tab');
  const widthError = page.locator('[data-field="output.width"] .field-error');
  await widthError.waitFor({ state: 'visible' });
  check((await widthError.innerText()).includes('invalid_scene'), 'a refused width is shown by the width', await widthError.innerText());
  await shot('field-error');
  n = await frames();
  await page.fill('input[name=width]', '480');
  await page.press('input[name=width]', 'Tab');
  await waitFrame(n);
  check(!(await widthError.isVisible()), 'the error clears when the render succeeds');

  // A file that is not OpenVDB: the server's 415 message by the file picker.
  const refused = await fetch(`${base}/v1/volumes`, {
    method: 'POST', headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/octet-stream' },
    body: readFileSync(data('elliotchance_vsql_test.vdb')),
  });
  const expected = (await refused.json()).error;
  check(refused.status === 415 && expected.code === 'not_openvdb', 'the server refuses the invalid file', `${refused.status} ${expected.code}`);
  await page.setInputFiles('#file', data('elliotchance_vsql_test.vdb'));
  const uploadError = page.locator('#drop .field-error');
  await uploadError.waitFor({ state: 'visible' });
  const shown = await uploadError.innerText();
  check(shown.includes(expected.message) && shown.includes('not_openvdb'), "the server's message is shown by the file picker", shown);
  await shot('refused');

  // Delete.
  page.once('dialog', (d) => d.accept());
  await page.click('#volumes tbody tr button:has-text("delete")');
  await page.waitForFunction(() => document.querySelectorAll('#volumes tbody tr').length === 0);
  check((await (await fetch(`${base}/v1/volumes`, { headers: { Authorization: `Bearer ${token}` } })).json()).volumes.length === 0,
    'delete removes the volume from the server');

  // The token only ever travels in the Authorization header.
  check(requests.every((r) => !r.url.includes(token)), 'the token is in no URL');
  const api = requests.filter((r) => r.url.includes('/v1/'));
  check(api.length > 0 && api.slice(1).every((r) => r.auth === `Bearer ${token}`), 'API calls after the dialog carry the token');
  check(requests.filter((r) => !r.url.includes('/v1/')).every((r) => r.auth === ''), 'the page and its assets load without it');
  check(!serverLog.includes(token), 'the token is not in the server log');
  check(problems.length === 0, 'no page errors', problems.join('; '));
}

try {
  await main();
} catch (e) {
  failed++;
  console.log(`FAILED: ${e.stack ?? e}`);
  console.log(serverLog.split('\n').slice(-20).join('\n'));
} finally {
  clearTimeout(watchdog);
  await cleanup();
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
