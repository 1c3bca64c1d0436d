// Runs bench/map-bench.html in headless Chromium and prints what it measured (JSON).
// Usage: node bench/run-map-bench.mjs [tags=50] [hz=10] [seconds=10] [min_render_interval_ms=40]
// SCREENSHOT=file.png also saves a picture of the map at the end.
// Needs /usr/bin/chromium (or CHROMIUM) and playwright-core, taken from web/e2e/node_modules.
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { createServer } from 'vite';

const here = dirname(fileURLToPath(import.meta.url));
const web = join(here, '..');
const require = createRequire(join(web, 'e2e', 'package.json'));
const { chromium } = require('playwright-core');
const [tags = '50', hz = '10', seconds = '10', minMs = '40'] = process.argv.slice(2);

const server = await createServer({ root: web, configFile: join(web, 'vite.config.ts'), server: { port: 0, host: '127.0.0.1' }, logLevel: 'error' });
await server.listen();
const url = server.resolvedUrls.local[0];
const args = process.getuid?.() === 0 ? ['--no-sandbox'] : [];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', args });
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => m.type() === 'error' && errors.push(m.text()));
  await page.goto(`${url}bench/map-bench.html?tags=${tags}&hz=${hz}&s=${seconds}&min_ms=${minMs}${process.env.BENCH_QUERY ? `&${process.env.BENCH_QUERY}` : ''}`);
  await page.waitForSelector('body[data-done=true]', { timeout: (Number(seconds) + 60) * 1000 });
  console.log(await page.textContent('#result'));
  if (process.env.SCREENSHOT) await page.screenshot({ path: process.env.SCREENSHOT });
  if (errors.length) {
    console.error('page errors:\n  ' + errors.join('\n  '));
    process.exitCode = 1;
  }
} finally {
  await browser.close();
  await server.close();
}
