// Renders one frame of the replay page to a PNG with headless Chromium:
//   node render.mjs FILE.csv OUT.png [--at T] [--size WxH] [--fov DEG]
// The page is served on 127.0.0.1 (serve.mjs) for the duration of the render.

import { writeFile } from 'node:fs/promises';
import { pathToFileURL } from 'node:url';
import { startServer } from './serve.mjs';
import { launchChromium } from './chromium.mjs';

/** Loads `csv` in the page, moves to time `at` [s] and returns the PNG bytes of a `width`×`height` window. */
export async function renderFrame(csv, { at = null, width = 1200, height = 720, fov = null } = {}) {
  const { server, url: base } = await startServer(csv);
  // The time goes in the URL too, so the first frame is framed around it.
  const url = base + (at === null ? '' : `&at=${at}`) + (fov === null ? '' : `&fov=${fov}`);
  const browser = await launchChromium();
  try {
    const page = await browser.newPage();
    page.setDefaultTimeout(120000);
    await page.setViewport({ width, height });
    await page.goto(url, { waitUntil: 'load' });
    const state = await page.evaluate(() => window.cotrackViewer.ready);
    if (!state.loaded) throw new Error(`page could not load ${csv}: ${state.error}`);
    if (at !== null) await page.evaluate((t) => window.cotrackViewer.seek(t), at);
    await page.evaluate(() => new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok))));
    return { png: await page.screenshot({ type: 'png' }), state: await page.evaluate(() => window.cotrackViewer.state()) };
  } finally {
    await browser.close();
    server.close();
  }
}

if (import.meta.url === pathToFileURL(process.argv[1]).href) {
  const args = process.argv.slice(2);
  const opt = (name) => { const i = args.indexOf(name); return i >= 0 ? args.splice(i, 2)[1] : null; };
  const at = opt('--at'), size = opt('--size'), fov = opt('--fov');
  if (args.length !== 2) {
    console.error('usage: node render.mjs FILE.csv OUT.png [--at T] [--size WxH] [--fov DEG]');
    process.exit(2);
  }
  const [width, height] = (size ?? '1200x720').split('x').map(Number);
  const { png, state } = await renderFrame(args[0], { at: at === null ? null : Number(at), width, height, fov: fov === null ? null : Number(fov) });
  await writeFile(args[1], png);
  console.log(`wrote ${args[1]} (${png.length} bytes): t = ${state.time} s, row ${state.row + 1}/${state.rows}, ` +
              `agents in view: [${state.visible_agents.join(', ')}]`);
}
