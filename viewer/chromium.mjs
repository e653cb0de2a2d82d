// Finds and launches the system's Chromium (Debian's package) for headless
// rendering; puppeteer-core downloads no browser of its own.

import { existsSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);

/** Path of a Chromium executable: $CHROMIUM, else the usual Debian/Ubuntu locations; null if none. */
export function findChromium() {
  const candidates = [process.env.CHROMIUM, '/usr/bin/chromium', '/usr/bin/chromium-browser', '/usr/bin/google-chrome'];
  return candidates.find((p) => p && existsSync(p)) ?? null;
}

/** Launches headless Chromium with software WebGL (SwiftShader: CI machines have no GPU). */
export async function launchChromium() {
  const executablePath = findChromium();
  if (!executablePath) throw new Error('no Chromium found (set $CHROMIUM or apt-get install chromium)');
  const puppeteer = require('puppeteer-core');
  return puppeteer.launch({
    executablePath,
    headless: true,
    // Generous limits: CI runs this beside compiler jobs on two cores.
    timeout: 120000,
    protocolTimeout: 300000,
    args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
           '--ignore-gpu-blocklist', '--hide-scrollbars', '--disable-extensions', '--no-first-run'],
  });
}
