#!/usr/bin/env node
// End-to-end tests of the dashboard (ctest web_e2e_test): real uwbd and uwbsim processes serving the
// built dashboard, driven by Debian's Chromium through playwright-core.
//
//   node web/e2e/run.mjs --uwbd BIN --uwbsim BIN --web DIR [--uwbctl BIN] [--scenario TOML] [--artifacts DIR] [--only NAME]
//
// --uwbctl (firmware keygen / sign for the firmware scenario) defaults to the uwbctl next to --uwbd.
//
// Screenshots of each step, and the processes' logs, are written to --artifacts (default
// ./web-e2e-artifacts). Prints one line per scenario and "N passed, N failed"; exit code 1 when any
// failed. Everything started is stopped at the end, also on failure or Ctrl-C.
import { mkdirSync, existsSync, rmSync } from 'node:fs';
import { resolve, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';
import { Site, launchBrowser } from './harness.mjs';
import { Scenarios, ORDER } from './scenarios.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const { values: opt } = parseArgs({
  options: {
    uwbd: { type: 'string' },
    uwbsim: { type: 'string' },
    uwbctl: { type: 'string' },
    web: { type: 'string' },
    scenario: { type: 'string', default: join(here, '../../firmware/sim/scenarios/paper-room.toml') },
    artifacts: { type: 'string', default: 'web-e2e-artifacts' },
    only: { type: 'string' },
  },
});
for (const k of ['uwbd', 'uwbsim', 'web']) {
  if (!opt[k]) {
    console.error(`run.mjs: --${k} is required (usage: run.mjs --uwbd BIN --uwbsim BIN --web DIR [--artifacts DIR])`);
    process.exit(2);
  }
}
const paths = {
  uwbd: resolve(opt.uwbd),
  uwbsim: resolve(opt.uwbsim),
  uwbctl: resolve(opt.uwbctl ?? join(dirname(resolve(opt.uwbd)), 'uwbctl')),
  web: resolve(opt.web),
  scenario: resolve(opt.scenario),
  artifacts: resolve(opt.artifacts),
};
for (const [k, p] of Object.entries(paths)) {
  if (k !== 'artifacts' && k !== 'uwbctl' && !existsSync(p)) { // uwbctl: checked by the scenario that needs it
    console.error(`run.mjs: --${k} ${p} does not exist${k === 'web' ? ' (build the `web` target)' : ''}`);
    process.exit(2);
  }
}
if (!existsSync(join(paths.web, 'index.html'))) {
  console.error(`run.mjs: ${paths.web} has no index.html (build the \`web\` target)`);
  process.exit(2);
}
rmSync(paths.artifacts, { recursive: true, force: true });
mkdirSync(paths.artifacts, { recursive: true });
console.log(`artifacts (screenshots, logs): ${paths.artifacts}`);

let passed = 0;
let failed = 0;
const site = new Site(paths);
let browser;
let scenarios;
try {
  const chosen = ORDER.filter(([, method]) => !opt.only || method.includes(opt.only));
  // Scenarios marked ownSite start (and stop) a site of their own; the shared one only when needed.
  if (chosen.some(([, , o]) => !o?.ownSite)) {
    const t0 = Date.now();
    await site.start();
    console.log(`site up in ${((Date.now() - t0) / 1000).toFixed(1)} s: ${site.baseUrl} (${site.siteDevices.length} boards approved)`);
  }
  browser = await launchBrowser();
  scenarios = new Scenarios(site, browser, paths.artifacts);
  for (const [name, method] of chosen) {
    const t = Date.now();
    try {
      await scenarios[method]();
      passed++;
      console.log(`ok   ${name} (${((Date.now() - t) / 1000).toFixed(1)} s)`);
    } catch (e) {
      failed++;
      console.log(`FAIL ${name}: ${e.stack ?? e}`);
    }
  }
} catch (e) {
  failed++;
  console.log(`FAIL setting up the site: ${e.stack ?? e}`);
} finally {
  if (scenarios) await scenarios.close();
  if (browser) await browser.close().catch(() => {});
  const stopped = await site.stop();
  for (const [name, r] of stopped) {
    if (r && r.code !== 0 && r.code !== null) console.log(`note: ${name} exited with code ${r.code}`);
    if (r && r.signal === 'SIGKILL') console.log(`note: ${name} did not stop on SIGTERM within 5 s`);
  }
}
console.log(`screenshots: ${paths.artifacts}`);
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
