// Browser test of the replay page (viewer/, docs/viewer.md): headless Chromium
// loads the page on real example CSVs, and the test checks what the page
// reports (window.cotrackViewer.state()) against each CSV parsed here, on its
// own (agents, rows, time after a click and after scrubs, play and pause), and pixel facts of
// screenshots: the FOV cones' in-view colour is present at a row where every
// agent sees the target and absent at a row where none does. At least one CSV
// must have both kinds of rows.
//
//   node viewer_test.mjs VIEWER_DIR FILE.csv[::PAGE_OPTIONS]...
//
// Exits 77 (CTest's SKIP_RETURN_CODE) with a line starting "SKIP" when Chromium
// or the viewer's npm packages are missing, 1 on a failed check.

import { existsSync, readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const SKIP = 77;
// Each CSV argument may carry page options after "::", e.g. FILE.csv::fov=35.
const [viewerDir, ...csvPaths] = process.argv.slice(2).map((p, i) => (i === 0 ? resolve(p) : p.replace(/^[^:]+/, (f) => resolve(f))));
if (!viewerDir || csvPaths.length === 0) {
  console.error('usage: node viewer_test.mjs VIEWER_DIR FILE.csv[::PAGE_OPTIONS]...');
  process.exit(2);
}
for (const pkg of ['three', 'puppeteer-core'])
  if (!existsSync(join(viewerDir, 'node_modules', pkg, 'package.json'))) {
    console.log(`SKIP: viewer/node_modules/${pkg} missing (scripts/install-viewer-deps.sh installs it)`);
    process.exit(SKIP);
  }
const { findChromium, launchChromium } = await import(pathToFileURL(join(viewerDir, 'chromium.mjs')).href);
if (!findChromium()) {
  console.log('SKIP: no Chromium (apt-get install chromium, or set $CHROMIUM)');
  process.exit(SKIP);
}
const { startServer } = await import(pathToFileURL(join(viewerDir, 'serve.mjs')).href);

// The FOV cone colours of viewer/src/scene.js (IN_VIEW_COLOR, TARGET_COLOR).
const IN_VIEW = [0x00, 0xc8, 0x53];
const TARGET = [0xff, 0x17, 0x44];

let failures = 0, passes = 0;
function check(ok, what, detail = '') {
  if (ok) ++passes; else ++failures;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
}

/** The CSV as the test reads it: header names, rows of numbers. */
function readCsv(path) {
  const lines = readFileSync(path, 'utf8').trim().split('\n');
  const names = lines[0].split(',');
  const rows = lines.slice(1).map((l) => l.split(',').map(Number));
  const col = (n) => { const i = names.indexOf(n); return i < 0 ? null : rows.map((r) => r[i]); };
  const agents = names.filter((n) => /^a\d+_x$/.test(n)).length;
  return { names, rows, col, agents, t: col('t') };
}

/** Counts pixels of a PNG within `tol` (sum of |Δ| over r, g, b) of each colour, decoded by the browser's image decoder. */
async function countColours(browser, png, colours, tol = 30) {
  const page = await browser.newPage();
  try {
    return await page.evaluate(async (b64, colours, tol) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width; c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data;
      const counts = colours.map(() => 0);
      for (let i = 0; i < d.length; i += 4)
        colours.forEach(([r, gg, b], k) => {
          if (Math.abs(d[i] - r) + Math.abs(d[i + 1] - gg) + Math.abs(d[i + 2] - b) <= tol) ++counts[k];
        });
      return { counts, pixels: d.length / 4 };
    }, Buffer.from(png).toString('base64'), colours, tol);
  } finally {
    await page.close();
  }
}

async function openPage(browser, csv, query) {
  const { server, url: base } = await startServer(csv);
  const url = query ? `${base}&${query}` : base;
  const page = await browser.newPage();
  page.setDefaultTimeout(120000);
  await page.setViewport({ width: 1000, height: 700 });
  page.on('pageerror', (e) => check(false, 'page runs without script errors', e.message));
  await page.goto(url, { waitUntil: 'load' });
  const state = await page.evaluate(() => window.cotrackViewer.ready);
  return { server, page, state };
}

/** Moves the timeline's slider to `row` the way a user's drag does (an input event), then returns the state. */
async function scrubTo(page, row) {
  await page.$eval('#scrub', (el, v) => { el.value = String(v); el.dispatchEvent(new Event('input', { bubbles: true })); }, row);
  await page.evaluate(() => new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok))));
  return page.evaluate(() => window.cotrackViewer.state());
}

const browser = await launchChromium();
let pixelChecked = 0;
try {
  for (const arg of csvPaths) {
    const [path, query] = arg.split('::');
    const csv = readCsv(path);
    const name = path.split('/').pop();
    const { server, page, state } = await openPage(browser, path, query);
    check(state.loaded === true, `${name}: page loads the CSV`, state.error ?? '');
    check(state.agents === csv.agents, `${name}: agents`, `page ${state.agents}, CSV ${csv.agents}`);
    check(state.rows === csv.rows.length, `${name}: rows`, `page ${state.rows}, CSV ${csv.rows.length}`);
    check(state.time === csv.t[0] && state.row === 0, `${name}: starts at the first row`, `t = ${state.time}`);

    // A real mouse click on the slider: the page must land on a CSV row and report its time.
    const box = await (await page.$('#scrub')).boundingBox();
    await page.mouse.click(box.x + box.width * 0.5, box.y + box.height / 2);
    const clicked = await page.evaluate(() => window.cotrackViewer.state());
    const expected = Math.round(0.5 * (csv.rows.length - 1));
    check(Math.abs(clicked.row - expected) <= Math.max(2, csv.rows.length / 100) && clicked.time === csv.t[clicked.row],
          `${name}: a click at the slider's middle shows the middle row and its time`,
          `row ${clicked.row} (≈${expected}), t = ${clicked.time}, CSV t = ${csv.t[clicked.row]}`);
    // Play (the button) from the slider's middle until the row moves on, with
    // no limit on how fast (the machine may be busy), then pause (the API, as
    // the run may have ended meanwhile): the row must stay.
    await page.select('#speed', '2');
    await page.click('#play');
    await page.waitForFunction((r) => window.cotrackViewer.state().row > r, { timeout: 120000 }, clicked.row);
    await page.evaluate(() => window.cotrackViewer.pause());
    const paused = await page.evaluate(() => window.cotrackViewer.state());
    await page.evaluate(() => new Promise((ok) => setTimeout(() => requestAnimationFrame(ok), 300)));
    const still = await page.evaluate(() => window.cotrackViewer.state());
    const label = await page.$eval('#play', (el) => el.textContent);
    check(paused.speed === 2 && !still.playing && label === 'play' && still.row === paused.row && paused.row > clicked.row &&
          still.time === csv.t[still.row], `${name}: play at 2× moves on, pause holds the row`,
          `row ${clicked.row} → ${paused.row}, then ${still.row}`);
    const last = csv.rows.length - 1;
    const end = await scrubTo(page, last);
    check(end.row === last && end.time === csv.t[last], `${name}: scrub to the last row`, `page t = ${end.time}, CSV t = ${csv.t[last]}`);

    if (csv.agents > 0) {
      const inView = (r) => Array.from({ length: csv.agents }, (_, k) => csv.col(`a${k}_in_view`)[r] > 0.5);
      const seeing = csv.rows.map((_, r) => inView(r).filter(Boolean).length);
      const rowIn = seeing.indexOf(csv.agents);  // every agent sees the target
      const rowOut = seeing.indexOf(0);          // nobody does
      const rows = [[rowIn, 'all in view'], [rowOut, 'none in view']].filter(([r]) => r >= 0);
      if (rows.length === 2) ++pixelChecked;
      for (const [row, label] of rows) {
        const s = await scrubTo(page, row);
        check(s.row === row && s.time === csv.t[row], `${name}: scrub to row ${row} (${label}): time`, `page t = ${s.time}, CSV t = ${csv.t[row]}`);
        const want = inView(row).flatMap((v, k) => (v ? [k] : []));
        check(JSON.stringify(s.visible_agents) === JSON.stringify(want), `${name} row ${row}: visible agents`,
              `page [${s.visible_agents}], CSV [${want}]`);
        const mirrored = JSON.parse(await page.$eval('#state', (el) => el.textContent));
        check(mirrored.row === row && mirrored.time === s.time, `${name} row ${row}: the DOM state matches`);
        const panel = await page.$eval('#facts', (el) => el.textContent);
        check(panel.includes(want.length ? want.map((k) => `a${k}`).join(', ') : 'none'), `${name} row ${row}: the panel names the visible agents`);
        // The 3D view alone: the panel's legend shows the same colours.
        await page.$eval('#panel', (el) => { el.style.visibility = 'hidden'; });
        const png = await (await page.$('#view canvas')).screenshot({ type: 'png' });
        await page.$eval('#panel', (el) => { el.style.visibility = ''; });
        const { counts: [green, red], pixels } = await countColours(browser, png, [IN_VIEW, TARGET]);
        check(red > 20, `${name} row ${row}: the target is drawn (the frame is not blank)`, `${red} target pixels of ${pixels}`);
        if (want.length) check(green > 100, `${name} row ${row}: in-view colour present`, `${green} pixels`);
        else check(green === 0, `${name} row ${row}: in-view colour absent`, `${green} pixels`);
      }
    }
    await page.close();
    server.close();
  }
  check(pixelChecked > 0, 'at least one CSV had rows with all agents in view and with none (pixel facts checked)');
} finally {
  await browser.close();
}
console.log(`${passes} passed, ${failures} failed`);
process.exit(failures ? 1 : 0);
