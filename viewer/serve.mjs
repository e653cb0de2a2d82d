// Static server for the replay page: the page's own files, three.js from
// node_modules and one CSV, on 127.0.0.1 only (the page fetches the CSV, which
// a file:// URL would not allow). Run: node serve.mjs FILE.csv [--port P] [--fov DEG].

import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { basename, dirname, extname, join, normalize, resolve, sep } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const HOST = '127.0.0.1';
const types = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.csv': 'text/csv; charset=utf-8', '.json': 'application/json', '.png': 'image/png',
};

/// Resolves `rel` inside `root`, or null if it would leave it (no "..", no absolute paths).
function inside(root, rel) {
  const full = normalize(join(root, rel));
  return full === root || full.startsWith(root + sep) ? full : null;
}

/// Starts the server for `csvPath` on `port` (0: any free port); resolves to
/// { server, url } where url opens the page on that CSV.
export async function startServer(csvPath, port = 0) {
  const csvFile = resolve(csvPath);
  await stat(csvFile);  // fail early, with the OS's message, on a missing file
  const csvName = encodeURIComponent(basename(csvFile));
  const routes = [
    ['/three/', resolve(here, 'node_modules/three')],
    ['/', resolve(here, 'src')],
  ];
  const server = createServer(async (req, res) => {
    try {
      const path = decodeURIComponent(new URL(req.url, 'http://localhost').pathname);
      let file = null;
      if (path === '/' || path === '/index.html') file = join(here, 'src', 'index.html');
      else if (path === `/csv/${decodeURIComponent(csvName)}`) file = csvFile;
      else {
        for (const [prefix, root] of routes)
          if (path.startsWith(prefix)) { file = inside(root, path.slice(prefix.length)); break; }
      }
      if (!file || !types[extname(file)]) throw Object.assign(new Error('not served'), { code: 'ENOENT' });
      const body = await readFile(file);
      res.writeHead(200, { 'Content-Type': types[extname(file)], 'Cache-Control': 'no-store' });
      res.end(body);
    } catch (e) {
      res.writeHead(e.code === 'ENOENT' || e.code === 'EISDIR' ? 404 : 500, { 'Content-Type': 'text/plain' });
      res.end('not found\n');
    }
  });
  await new Promise((ok, fail) => { server.once('error', fail); server.listen(port, HOST, ok); });
  const url = `http://${HOST}:${server.address().port}/?csv=/csv/${csvName}`;
  return { server, url };
}

if (import.meta.url === pathToFileURL(process.argv[1]).href) {
  const args = process.argv.slice(2);
  const portAt = args.indexOf('--port');
  const port = portAt >= 0 ? Number(args.splice(portAt, 2)[1]) : 8765;
  const fovAt = args.indexOf('--fov');
  const fov = fovAt >= 0 ? `&fov=${Number(args.splice(fovAt, 2)[1])}` : '';
  if (args.length !== 1) {
    console.error('usage: node serve.mjs FILE.csv [--port P] [--fov DEG]');
    process.exit(2);
  }
  const { url: base } = await startServer(args[0], port);
  const url = base + fov;
  console.log(`serving ${args[0]} on 127.0.0.1 only; open ${url}`);
  console.log('Ctrl-C stops the server.');
}
