// The e2e harness: a real simulated site (uwbd + uwbsim processes on loopback) serving the built
// dashboard, and Debian's Chromium driven by playwright-core.
//
// Site.start(): free loopback ports; `uwbsim --write-survey --calibrated` writes the paper room's
// survey (options.calibrated = false: the survey holds the nominal 16385-tick delays and the boards
// run their true, spread delays, as the calibration test needs); uwbd starts with a temporary state dir, `--enroll manual`, that survey and
// `--web-root` the built dashboard; the admin token is read from <state-dir>/admin.token; `uwbsim`
// runs the scenario's boards in real time against it; the harness approves the scenario's boards
// through the REST API (so that a later board stays pending for the devices test) and waits for the
// first server estimate. Site.stop() ends every process it started (SIGTERM, then SIGKILL after 5 s)
// and is also run on exit and on SIGINT/SIGTERM of this process, so nothing is left running.
// Every process's output goes to <artifacts>/<name>.log.
import { spawn, spawnSync } from 'node:child_process';
import { createSocket } from 'node:dgram';
import { createWriteStream, mkdtempSync, readFileSync, rmSync, writeFileSync, existsSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/** Polls `fn` until it returns a truthy value; throws `what` after `timeoutMs`. */
export async function waitFor(what, fn, timeoutMs = 30000, everyMs = 200) {
  const deadline = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try {
      const v = await fn();
      if (v) return v;
    } catch (e) {
      last = e;
    }
    if (Date.now() > deadline) {
      throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}${last ? ` (last error: ${last.message})` : ''}`);
    }
    await sleep(everyMs);
  }
}

function freeTcpPort() {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

function freeUdpPort() {
  return new Promise((resolve, reject) => {
    const s = createSocket('udp4');
    s.once('error', reject);
    s.bind(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

const live = new Set(); // every child process still running, for the exit hooks
function killAll(signal) {
  for (const p of live) {
    try {
      p.kill(signal);
    } catch {
      /* already gone */
    }
  }
}
process.on('exit', () => killAll('SIGKILL'));
for (const sig of ['SIGINT', 'SIGTERM']) {
  process.on(sig, () => {
    killAll('SIGTERM');
    process.exit(130);
  });
}

class Child {
  constructor(name, cmd, args, logDir) {
    this.name = name;
    this.log = join(logDir, `${name}.log`);
    const out = createWriteStream(this.log);
    out.write(`$ ${cmd} ${args.join(' ')}\n`);
    this.proc = spawn(cmd, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    this.proc.stdout.pipe(out);
    this.proc.stderr.pipe(out);
    this.exited = new Promise((resolve) => {
      this.proc.on('exit', (code, signal) => {
        live.delete(this.proc);
        this.exit = { code, signal };
        resolve(this.exit);
      });
    });
    live.add(this.proc);
  }

  get running() {
    return this.exit === undefined;
  }

  /** SIGTERM, then SIGKILL if still running after `graceMs`. Resolves with the exit status. */
  async stop(graceMs = 5000) {
    if (!this.running) return this.exit;
    this.proc.kill('SIGTERM');
    const timer = setTimeout(() => this.proc.kill('SIGKILL'), graceMs);
    const r = await this.exited;
    clearTimeout(timer);
    return r;
  }
}

export class Site {
  /** paths: { uwbd, uwbsim, uwbctl, web, scenario, artifacts }; options: { calibrated = true, name = '',
   *  uwbdArgs = [], simArgs = [] } (`name` prefixes the log files, for a second site in one run;
   *  uwbdArgs / simArgs are added to uwbd's and the boards' uwbsim command lines, e.g. release keys). */
  constructor(paths, { calibrated = true, name = '', uwbdArgs = [], simArgs = [] } = {}) {
    this.paths = paths;
    this.calibrated = calibrated;
    this.name = name;
    this.uwbdArgs = uwbdArgs;
    this.simArgs = simArgs;
    this.children = [];
    this.dir = mkdtempSync(join(tmpdir(), 'uwb-e2e-'));
    this.stateDir = join(this.dir, 'state');
  }

  get baseUrl() {
    return `http://127.0.0.1:${this.httpPort}/`;
  }

  spawn(name, cmd, args) {
    const c = new Child(this.name + name, cmd, args, this.paths.artifacts);
    this.children.push(c);
    return c;
  }

  async start() {
    const { uwbd, uwbsim, web, scenario } = this.paths;
    this.httpPort = await freeTcpPort();
    this.grpcPort = await freeTcpPort();
    this.udpPort = await freeUdpPort();
    const survey = join(this.dir, 'survey.csv');
    const cal = this.calibrated ? ['--calibrated'] : [];
    const w = spawnSync(uwbsim, ['--scenario', scenario, '--write-survey', survey, ...cal], { encoding: 'utf8' });
    if (w.status !== 0) throw new Error(`uwbsim --write-survey failed (${w.status}): ${w.stderr}`);
    this.survey = readFileSync(survey, 'utf8');

    this.uwbd = this.spawn('uwbd', uwbd, [
      '--state-dir', this.stateDir, '--bind', '127.0.0.1', '--enroll', 'manual', '--survey', survey,
      '--http-port', String(this.httpPort), '--udp-port', String(this.udpPort), '--grpc-port', String(this.grpcPort),
      '--web-root', web, '--log-level', 'info', ...this.uwbdArgs,
    ]);
    await waitFor('uwbd /healthz', async () => {
      if (!this.uwbd.running) throw new Error(`uwbd exited ${JSON.stringify(this.uwbd.exit)}; see ${this.uwbd.log}`);
      const r = await fetch(`${this.baseUrl}healthz`);
      return r.status === 200;
    }, 30000);
    const tokenFile = join(this.stateDir, 'admin.token');
    this.token = await waitFor('admin.token', () => existsSync(tokenFile) && readFileSync(tokenFile, 'utf8').trim());

    // The boards of the scenario, in real time; they appear as pending and the harness approves them.
    this.boards = this.spawn('uwbsim', uwbsim, [
      '--scenario', scenario, '--gateway', `127.0.0.1:${this.udpPort}`,
      '--gateway-key', join(this.stateDir, 'gateway.pub'), ...cal, '--quiet', ...this.simArgs,
    ]);
    const expected = this.survey.trim().split('\n').length - 1 + this.scenarioTagCount(); // anchors + tags
    const approved = new Set();
    await waitFor(`${expected} boards approved`, async () => {
      if (!this.boards.running) throw new Error(`uwbsim exited ${JSON.stringify(this.boards.exit)}; see ${this.boards.log}`);
      const { devices = [] } = await this.api('GET', '/v1/devices');
      for (const d of devices) {
        if (d.state === 'DEVICE_STATE_PENDING' && !approved.has(d.id)) {
          await this.api('POST', `/v1/devices/${d.id}:approve`, {});
          approved.add(d.id);
        } else if (d.state === 'DEVICE_STATE_APPROVED') {
          approved.add(d.id);
        }
      }
      return approved.size >= expected;
    }, 60000, 500);
    this.siteDevices = [...approved];
    // Position updates flow once the tag has its config and ranges: the hub has published some.
    await waitFor('position updates (uwbd_hub_published_total > 0)', async () => {
      const m = await (await fetch(`${this.baseUrl}metrics`)).text();
      const v = m.match(/^uwbd_hub_published_total(?:\{[^}]*\})? (\S+)$/m);
      return v && Number(v[1]) > 0;
    }, 60000, 500);
    const { devices = [] } = await this.api('GET', '/v1/devices');
    this.tagIds = devices.filter((d) => d.role === 'ROLE_TAG' && this.siteDevices.includes(d.id)).map((d) => d.id);
  }

  /** Number of [[tags]] in the scenario file. */
  scenarioTagCount() {
    return (readFileSync(this.paths.scenario, 'utf8').match(/^\s*\[\[tags\]\]/gm) ?? []).length;
  }

  /**
   * Starts one more real-time board that the survey does not name (anchor `id` at `position`): with
   * `--enroll manual` it stays pending until someone approves it. Returns the uwbd device id.
   */
  async startLateBoard(id = 0x07, position = [4.0, 4.0, 2.5]) {
    const scenario = readFileSync(this.paths.scenario, 'utf8');
    // Keep [site], [phy], [channel], [sim] and [ranging] of the site; one anchor, no tags.
    const sections = scenario.split(/^(?=\[)/m).filter((s) => !/^\[\[(anchors|tags|walls)\]\]/.test(s));
    const text = sections.join('') + `\n[[anchors]]\nid = ${id}\nposition = [${position.join(', ')}]\n`;
    const file = join(this.dir, 'late-board.toml');
    writeFileSync(file, text);
    const before = new Set(((await this.api('GET', '/v1/devices')).devices ?? []).map((d) => d.id));
    this.late = this.spawn('uwbsim-late', this.paths.uwbsim, [
      '--scenario', file, '--gateway', `127.0.0.1:${this.udpPort}`,
      '--gateway-key', join(this.stateDir, 'gateway.pub'), '--calibrated', '--quiet',
    ]);
    const dev = await waitFor('the late board to show up pending', async () => {
      if (!this.late.running) throw new Error(`uwbsim-late exited ${JSON.stringify(this.late.exit)}; see ${this.late.log}`);
      const { devices = [] } = await this.api('GET', '/v1/devices');
      return devices.find((d) => !before.has(d.id) && d.state === 'DEVICE_STATE_PENDING');
    }, 30000, 300);
    return dev.id;
  }

  /** One REST call with the admin token; returns the parsed JSON, throws on a non-2xx status. */
  async api(method, path, body, token = this.token) {
    const r = await fetch(`${this.baseUrl.replace(/\/$/, '')}${path}`, {
      method,
      headers: { Authorization: `Bearer ${token}`, ...(body !== undefined ? { 'Content-Type': 'application/json' } : {}) },
      body: body !== undefined ? JSON.stringify(body) : undefined,
    });
    const text = await r.text();
    if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${text}`);
    return text ? JSON.parse(text) : {};
  }

  /** Stops every process (reverse start order) and removes the temporary directory. */
  async stop() {
    const results = [];
    for (const c of [...this.children].reverse()) results.push([c.name, await c.stop()]);
    rmSync(this.dir, { recursive: true, force: true });
    return results;
  }
}

/** Launches Debian's Chromium headless. */
export async function launchBrowser() {
  let chromium;
  try {
    ({ chromium } = await import('playwright-core'));
  } catch (e) {
    throw new Error(`playwright-core is not installed in web/e2e (run deploy/install-deps.sh): ${e.message}`);
  }
  const executablePath = process.env.UWB_CHROMIUM ?? '/usr/bin/chromium';
  if (!existsSync(executablePath)) {
    throw new Error(`${executablePath} not found (deploy/install-deps.sh installs Debian's chromium)`);
  }
  return chromium.launch({ executablePath, headless: true, args: ['--no-sandbox'] });
}

/**
 * A new page in its own context that records every console error and uncaught page error in
 * `page.errors` (unless `allow(text)` says the message is expected).
 */
export async function newPage(browser, contextOptions = {}) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, ...contextOptions });
  const page = await context.newPage();
  page.errors = [];
  page.allowed = [];
  const record = (text) => {
    if (page.allowed.some((re) => re.test(text))) return;
    page.errors.push(text);
  };
  page.on('console', (msg) => {
    if (msg.type() === 'error') record(`console.error: ${msg.text()} (${msg.location()?.url ?? ''})`);
  });
  page.on('pageerror', (err) => record(`page error: ${err.message}`));
  page.on('requestfailed', (req) => {
    // A WebSocket or fetch cut by navigation/close is not a page fault; anything else is.
    const f = req.failure()?.errorText ?? '';
    if (!/ERR_ABORTED/.test(f)) record(`request failed: ${req.url()} ${f}`);
  });
  return page;
}
