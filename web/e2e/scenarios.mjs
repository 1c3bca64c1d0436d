// The dashboard's end-to-end scenarios (issue 6), each on a fresh browser context against the one
// running Site. A scenario throws on failure; every page must end without console errors.
// Selectors are the dashboard's data-testid attributes (login-*, nav-*, conn-state, map,
// anchor-marker, tag-marker, heatmap-*, survey-table, anchor-row, anchor-*, ack-status, ack-board,
// devices-table, device-row, device-approve, diag-*, fw-*, ro-*, rollout-*), which the dashboard keeps stable for these tests.
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { waitFor, newPage, sleep, Site } from './harness.mjs';

const tid = (page, id) => page.getByTestId(id);

export class Scenarios {
  constructor(site, browser, artifacts) {
    this.site = site;
    this.browser = browser;
    this.artifacts = artifacts;
    this.shot = 0;
    this.pages = [];
  }

  async screenshot(page, name) {
    const file = join(this.artifacts, `${String(++this.shot).padStart(2, '0')}-${name}.png`);
    await page.screenshot({ path: file, fullPage: false });
    return file;
  }

  /** A page already logged in (token in localStorage before any script runs). */
  async loggedInPage(hash = '#/map', site = this.site, allowed = []) {
    const page = await newPage(this.browser);
    this.pages.push(page);
    page.allowed.push(...allowed);
    await page.context().addInitScript((token) => localStorage.setItem('uwb.token', token), site.token);
    await page.goto(site.baseUrl + hash);
    await waitFor('the live stream to open', async () => (await tid(page, 'conn-state').getAttribute('data-state')) === 'open', 20000);
    return page;
  }

  static assertNoErrors(page, where) {
    if (page.errors.length) throw new Error(`console errors on ${where}:\n  ${page.errors.join('\n  ')}`);
  }

  async login() {
    const page = await newPage(this.browser);
    this.pages.push(page);
    await page.goto(this.site.baseUrl);
    await page.waitForURL(/#\/login$/, { timeout: 15000 });
    await tid(page, 'login-token').waitFor({ state: 'visible' });
    await this.screenshot(page, 'login');

    // A wrong token: the server's message is shown. The browser logs the refused request (401).
    const bad = `uwb_000000000000_${'0'.repeat(64)}`;
    const server = await fetch(`${this.site.baseUrl}v1/sites`, { headers: { Authorization: `Bearer ${bad}` } });
    const serverMessage = (await server.json()).message;
    if (server.status !== 401 || !serverMessage) throw new Error(`expected a 401 with a message, got ${server.status}`);
    page.allowed.push(/status of 401/);
    await tid(page, 'login-token').fill(bad);
    await tid(page, 'login-submit').click();
    const err = tid(page, 'login-error');
    await err.waitFor({ state: 'visible', timeout: 10000 });
    const shown = (await err.textContent()).trim();
    if (!shown.includes(serverMessage)) throw new Error(`login error shows "${shown}", the server said "${serverMessage}"`);
    if (await page.evaluate(() => localStorage.getItem('uwb.token'))) throw new Error('a refused token was stored');
    await this.screenshot(page, 'login-wrong-token');
    page.allowed.pop();

    await tid(page, 'login-token').fill(this.site.token);
    await tid(page, 'login-submit').click();
    await page.waitForURL(/#\/map$/, { timeout: 15000 });
    await tid(page, 'nav-map').waitFor({ state: 'visible' });
    const stored = await page.evaluate(() => localStorage.getItem('uwb.token'));
    if (stored !== this.site.token) throw new Error('the token was not kept in localStorage uwb.token');
    await waitFor('conn-state open', async () => (await tid(page, 'conn-state').getAttribute('data-state')) === 'open', 20000);
    await this.screenshot(page, 'logged-in');
    Scenarios.assertNoErrors(page, 'the login page');

    // Logging out forgets the token and shows the login page again.
    await tid(page, 'logout').click();
    await page.waitForURL(/#\/login$/, { timeout: 10000 });
    if (await page.evaluate(() => localStorage.getItem('uwb.token'))) throw new Error('logout left the token stored');
    Scenarios.assertNoErrors(page, 'logout');
  }

  async mapShowsAnchorsAndMovingTag() {
    const page = await this.loggedInPage('#/map');
    await tid(page, 'map').waitFor({ state: 'visible' });
    const { anchors = [] } = await this.site.api('GET', '/v1/anchors');
    const want = anchors.map((a) => a.id).sort();
    if (want.length !== 5) throw new Error(`the paper room should have 5 anchors, the API lists ${want.length}`);
    const markers = tid(page, 'anchor-marker');
    await waitFor('5 anchor markers', async () => (await markers.count()) === 5, 15000);
    const ids = (await markers.evaluateAll((els) => els.map((e) => e.getAttribute('data-anchor-id')))).sort();
    if (JSON.stringify(ids) !== JSON.stringify(want)) throw new Error(`anchor markers ${ids}, survey ${want}`);

    const tag = tid(page, 'tag-marker').first();
    await tag.waitFor({ state: 'attached', timeout: 20000 });
    const read = async () => ({
      id: await tag.getAttribute('data-tag-id'),
      x: Number(await tag.getAttribute('data-x')),
      y: Number(await tag.getAttribute('data-y')),
      cc: await tag.getAttribute('data-crosscheck'),
    });
    const p0 = await read();
    for (const p of [p0]) {
      if (!Number.isFinite(p.x) || !Number.isFinite(p.y)) throw new Error(`tag marker position ${p.x},${p.y}`);
      if (p.x < -1 || p.x > 11 || p.y < -1 || p.y > 9) throw new Error(`tag at ${p.x},${p.y} is outside the room`);
      if (!['agree', 'diverged', 'no_data'].includes(p.cc)) throw new Error(`data-crosscheck="${p.cc}"`);
    }
    await this.screenshot(page, 'map-anchors-and-tag');
    // The simulated tag walks a loop at 1 m/s: the marker must follow it.
    const p1 = await waitFor('the tag marker to move by 0.5 m', async () => {
      const p = await read();
      return Math.hypot(p.x - p0.x, p.y - p0.y) >= 0.5 && p;
    }, 20000, 250);
    if (p1.id !== p0.id) throw new Error(`tag id changed ${p0.id} -> ${p1.id}`);
    if (!this.site.tagIds.includes(p1.id)) throw new Error(`tag marker ${p1.id} is not a tag of the site (${this.site.tagIds})`);
    await this.screenshot(page, 'map-tag-moved');
    Scenarios.assertNoErrors(page, 'the map');
    this.tagId = p1.id;
  }

  async heatmap() {
    const page = await this.loggedInPage('#/map');
    await tid(page, 'map').waitFor({ state: 'visible' });
    await tid(page, 'heatmap-toggle').check();
    const layer = page.locator('[data-testid="heatmap-layer"][data-ready="true"]');
    await layer.waitFor({ state: 'visible', timeout: 20000 });
    const maxErr = Number(await layer.getAttribute('data-max-error-m'));
    if (!(maxErr > 0 && maxErr < 100)) throw new Error(`heatmap data-max-error-m = ${maxErr}`);
    await this.screenshot(page, 'heatmap');
    await tid(page, 'heatmap-toggle').uncheck();
    await waitFor('the heatmap to hide', async () => !(await tid(page, 'heatmap-layer').isVisible()), 10000);
    Scenarios.assertNoErrors(page, 'the heatmap');
  }

  async surveyEditIsAckedByEveryBoard() {
    const page = await this.loggedInPage('#/survey');
    await tid(page, 'survey-table').waitFor({ state: 'visible' });
    await waitFor('5 anchor rows', async () => (await tid(page, 'anchor-row').count()) === 5, 15000);
    const { anchors } = await this.site.api('GET', '/v1/anchors');
    const a = anchors[0];
    const row = page.locator(`[data-testid="anchor-row"][data-anchor-id="${a.id}"]`);
    const z = row.getByTestId('anchor-z');
    const shownZ = Number(await z.inputValue());
    if (Math.abs(shownZ - a.z_m) > 0.005) throw new Error(`row ${a.id} shows z ${shownZ}, the API ${a.z_m}`);
    const newZ = Math.round((a.z_m + 0.05) * 100) / 100;
    await z.fill(String(newZ));
    await z.press('Enter');

    const status = tid(page, 'ack-status');
    await status.waitFor({ state: 'visible', timeout: 15000 });
    const updated = await waitFor('the anchor to be saved', async () => {
      const r = await this.site.api('GET', `/v1/anchors/${encodeURIComponent(a.id)}`);
      const an = r.anchor ?? r;
      return Math.abs(an.z_m - newZ) < 1e-6 && an;
    }, 15000);
    if (BigInt(updated.version) <= BigInt(a.version)) throw new Error(`anchor version ${a.version} -> ${updated.version}`);
    const revision = await waitFor('ack-status data-revision', async () => status.getAttribute('data-revision'), 10000);
    await this.screenshot(page, 'survey-saved');

    // Every approved board of the site acks the new revision, and the panel says so.
    const boards = this.site.siteDevices;
    await waitFor(`all ${boards.length} boards to ack revision ${revision}`, async () => {
      const acks = await tid(page, 'ack-board').evaluateAll((els) =>
        els.map((e) => [e.getAttribute('data-device-id'), e.getAttribute('data-acked')]));
      const acked = new Set(acks.filter(([, v]) => v === 'true').map(([id]) => id));
      return boards.every((b) => acked.has(b));
    }, 90000, 500);
    if ((await status.getAttribute('data-revision')) !== revision) throw new Error('ack-status revision changed under the test');
    // The page's revision is the gateway's, and the gateway agrees that every board has it.
    const cfg = await this.site.api('GET', '/v1/config/status');
    if (BigInt(cfg.latest_revision) < BigInt(revision)) throw new Error(`page revision ${revision}, gateway ${cfg.latest_revision}`);
    for (const b of boards) {
      const st = (cfg.boards ?? []).find((x) => x.device_id === b);
      if (!st || BigInt(st.acked_revision) < BigInt(revision)) {
        throw new Error(`the API says board ${b} acked ${st?.acked_revision}, the page shows revision ${revision} acked`);
      }
    }
    await this.screenshot(page, 'survey-acked');
    Scenarios.assertNoErrors(page, 'the survey');
  }

  async approvePendingBoard() {
    const id = await this.site.startLateBoard();
    const page = await this.loggedInPage('#/devices');
    await tid(page, 'devices-table').waitFor({ state: 'visible' });
    const row = page.locator(`[data-testid="device-row"][data-device-id="${id}"]`);
    await waitFor(`board ${id} listed as pending`, async () => (await row.getAttribute('data-state')) === 'DEVICE_STATE_PENDING', 20000);
    // Issue 10: one form of board ids, "0x" + 16 lower-case hex digits, in the API and on the page.
    if (!/^0x[0-9a-f]{16}$/.test(id)) throw new Error(`the API lists board id ${id}, not 0x + 16 hex digits`);
    const shown = (await row.locator('th').first().textContent())?.trim();
    if (shown !== id) throw new Error(`the devices page shows board ${shown}, the API ${id}`);
    await this.screenshot(page, 'devices-pending');
    await row.getByTestId('device-approve').click();
    await waitFor(`board ${id} approved on the page`, async () => (await row.getAttribute('data-state')) === 'DEVICE_STATE_APPROVED', 20000);
    const d = await this.site.api('GET', `/v1/devices/${id}`);
    const state = (d.device ?? d).state;
    if (state !== 'DEVICE_STATE_APPROVED') throw new Error(`the API says board ${id} is ${state}`);
    await this.screenshot(page, 'devices-approved');
    Scenarios.assertNoErrors(page, 'the devices page');
  }

  async diagnostics() {
    const tag = this.tagId ?? this.site.tagIds[0];
    const page = await this.loggedInPage(`#/diagnostics/${tag}`);
    await tid(page, 'diag-residuals-chart').waitFor({ state: 'visible', timeout: 15000 });
    await tid(page, 'diag-test-ratio-chart').waitFor({ state: 'visible', timeout: 15000 });
    await waitFor('an update rate', async () => /\d/.test((await tid(page, 'diag-update-rate').textContent()) ?? ''), 20000);
    await this.screenshot(page, 'diagnostics');
    Scenarios.assertNoErrors(page, 'the diagnostics page');
  }

  /** A tablet-sized touch screen, used by keyboard only: log in, then reach the devices page by Tab. */
  async keyboardOnTablet() {
    const width = 768;
    const page = await newPage(this.browser, { viewport: { width, height: 1024 }, hasTouch: true });
    this.pages.push(page);
    await page.goto(this.site.baseUrl);
    await page.waitForURL(/#\/login$/, { timeout: 15000 });
    await tid(page, 'login-token').waitFor({ state: 'visible' });
    const focused = () => page.evaluate(() => document.activeElement?.getAttribute('data-testid') ?? '');
    await waitFor('the token field to have the focus', async () => (await focused()) === 'login-token', 5000);
    await page.keyboard.type(this.site.token);
    await page.keyboard.press('Enter');
    await page.waitForURL(/#\/map$/, { timeout: 15000 });
    let reached = false;
    for (let i = 0; i < 30 && !reached; i++) {
      await page.keyboard.press('Tab');
      reached = (await focused()) === 'nav-devices';
    }
    if (!reached) throw new Error('Tab never reached the Devices link');
    await page.keyboard.press('Enter');
    await page.waitForURL(/#\/devices$/, { timeout: 10000 });
    await tid(page, 'devices-table').waitFor({ state: 'visible' });
    await waitFor('device rows', async () => (await tid(page, 'device-row').count()) >= this.site.siteDevices.length, 15000);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth);
    if (overflow > width + 1) throw new Error(`the devices page is ${overflow} px wide on a ${width} px screen`);
    // Every row's actions can be reached: where the table is wider than the screen its box scrolls,
    // and a scrolled-to button is fully on screen and the element under its centre.
    const buttons = tid(page, 'device-identify');
    const cut = await buttons.evaluateAll((els, w) => els.filter((e) => e.getBoundingClientRect().right > w + 0.5).length, width);
    if (cut) console.log(`note: on a ${width} px screen ${cut} Identify buttons start off screen (the table scrolls sideways)`);
    for (let i = 0; i < (await buttons.count()); i++) {
      const b = buttons.nth(i);
      await b.scrollIntoViewIfNeeded();
      const ok = await b.evaluate((e, w) => {
        const r = e.getBoundingClientRect();
        const hit = document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2);
        return r.left >= 0 && r.right <= w + 0.5 && (hit === e || e.contains(hit));
      }, width);
      if (!ok) throw new Error(`row ${i}: its Identify button cannot be brought on screen on a ${width} px screen`);
    }
    await this.screenshot(page, 'tablet-devices-by-keyboard');
    Scenarios.assertNoErrors(page, 'the tablet pages');
  }

  /** Screen <-> site mapping of the map from two anchor markers (CRS.Simple: x right, y up, one
   *  scale `k` px/m), and the anchors' extent. */
  async siteScreen(page) {
    const markers = tid(page, 'anchor-marker');
    const { anchors = [] } = await this.site.api('GET', '/v1/anchors');
    const byId = new Map(anchors.map((a) => [a.id, a]));
    const seen = [];
    for (let i = 0; i < 5; i++) {
      const m = markers.nth(i);
      const b = await m.boundingBox();
      seen.push({ a: byId.get(await m.getAttribute('data-anchor-id')), sx: b.x + b.width / 2, sy: b.y + b.height / 2 });
    }
    const [p, q] = seen.reduce((best, u) => {
      for (const v of seen) if (Math.abs(u.a.x_m - v.a.x_m) > Math.abs(best[0].a.x_m - best[1].a.x_m)) best = [u, v];
      return best;
    }, [seen[0], seen[1]]);
    const k = (q.sx - p.sx) / (q.a.x_m - p.a.x_m);
    const screen = (x, y) => ({ x: p.sx + (x - p.a.x_m) * k, y: p.sy - (y - p.a.y_m) * k });
    const xs = anchors.map((a) => a.x_m), ys = anchors.map((a) => a.y_m);
    const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    return { k, screen, x0, x1, y0, y1 };
  }

  /**
   * Issue 11: the site bounds drawn on the map. Four clicks and Enter draw the floor polygon, which the
   * API then stores with the site; the height range is set in its dialog; a self-crossing polygon is
   * refused naming the problem and the stored one stays; Clear removes them again.
   */
  async siteBounds() {
    const page = await this.loggedInPage('#/map');
    await tid(page, 'map').waitFor({ state: 'visible' });
    const markers = tid(page, 'anchor-marker');
    await waitFor('5 anchor markers', async () => (await markers.count()) === 5, 15000);
    const { k, screen, x0, x1, y0, y1 } = await this.siteScreen(page);
    const inset = (a, b, t) => a + (b - a) * t;
    const corners = [[inset(x0, x1, 0.1), inset(y0, y1, 0.1)], [inset(x0, x1, 0.9), inset(y0, y1, 0.1)],
      [inset(x0, x1, 0.9), inset(y0, y1, 0.9)], [inset(x0, x1, 0.1), inset(y0, y1, 0.9)]];
    const draw = async (points) => {
      await tid(page, 'bounds-draw').click();
      for (const [x, y] of points) {
        const s = screen(x, y);
        await page.mouse.click(s.x, s.y);
      }
      await page.keyboard.press('Enter');
    };
    const storedSite = async () => {
      const { sites = [] } = await this.site.api('GET', '/v1/sites');
      return sites.find((s) => s.bounds?.floor?.length) ?? null;
    };

    await draw(corners);
    const summary = tid(page, 'bounds-summary');
    await waitFor('the bounds summary to show 4 corners', async () => (await summary.getAttribute('data-vertices')) === '4', 10000);
    const site = await waitFor('the API to list the drawn bounds', storedSite, 10000);
    const tol = 2 / k + 0.002; // two pixels
    site.bounds.floor.forEach((v, i) => {
      const [x, y] = corners[i];
      if (Math.abs((v.x_m ?? 0) - x) > tol || Math.abs((v.y_m ?? 0) - y) > tol) {
        throw new Error(`stored corner ${i} (${v.x_m}, ${v.y_m}), drawn (${x.toFixed(3)}, ${y.toFixed(3)}), tolerance ${tol.toFixed(3)} m`);
      }
    });
    await waitFor('4 vertex handles and the outline', async () =>
      (await tid(page, 'bounds-vertex').count()) === 4 && (await page.locator('path.site-bounds').count()) === 1, 10000);
    await this.screenshot(page, 'site-bounds-drawn');

    // Height range.
    await tid(page, 'bounds-height').click();
    await tid(page, 'bounds-z-min').fill('0');
    await tid(page, 'bounds-z-max').fill('3.2');
    await tid(page, 'bounds-height-ok').click();
    await waitFor('the summary to show the height range', async () => (await summary.getAttribute('data-z-max')) === '3.2', 10000);
    const withZ = await storedSite();
    if (withZ.bounds.z_max_m !== 3.2 || (withZ.bounds.z_min_m ?? 0) !== 0 || withZ.bounds.floor.length !== 4) {
      throw new Error(`stored bounds after the height range: ${JSON.stringify(withZ.bounds)}`);
    }

    // A self-crossing polygon is refused with the reason; the stored bounds stay.
    const at = (tx, ty) => [inset(x0, x1, tx), inset(y0, y1, ty)];
    await draw([at(0.1, 0.1), at(0.9, 0.7), at(0.9, 0.1), at(0.1, 0.8)]);  // a bow tie with some area
    const err = page.locator('[data-testid="toast"]', { hasText: 'edges cross each other' });
    await err.first().waitFor({ state: 'visible', timeout: 10000 });
    const after = await storedSite();
    if (JSON.stringify(after.bounds) !== JSON.stringify(withZ.bounds)) throw new Error(`a refused polygon changed the stored bounds: ${JSON.stringify(after.bounds)}`);
    await this.screenshot(page, 'site-bounds-refused');

    // Cleared again (later runs start without bounds).
    await tid(page, 'bounds-clear').click();
    await waitFor('the summary to show no bounds', async () => (await summary.getAttribute('data-vertices')) === '0', 10000);
    if (await storedSite()) throw new Error('Clear bounds left bounds stored');
    Scenarios.assertNoErrors(page, 'the site bounds tools');
  }

  /**
   * Issue 12: walls and obstacles in the site settings, drawn on the map and stored with the site; the
   * heatmap counts only the anchors in line of sight (a wall across the room leaves cells with fewer
   * than 4); each tag in the list shows its asked and achieved rate; removing them clears the site.
   */
  async siteLayout() {
    const page = await this.loggedInPage('#/map');
    await tid(page, 'map').waitFor({ state: 'visible' });
    await waitFor('5 anchor markers', async () => (await tid(page, 'anchor-marker').count()) === 5, 15000);
    const { screen, x0, x1, y0, y1 } = await this.siteScreen(page);
    const at = (tx, ty) => screen(x0 + (x1 - x0) * tx, y0 + (y1 - y0) * ty);
    const storedSite = async () => {
      const { sites = [] } = await this.site.api('GET', '/v1/sites');
      return sites[0] ?? null;
    };

    // The tag list shows a measured rate (the simulated tag ranges at its configured rate).
    const rate = tid(page, 'tag-rate').first();
    await waitFor('a tag rate above 1 Hz', async () => Number(await rate.getAttribute('data-achieved-hz')) > 1, 20000);
    if (!/Hz/.test((await rate.textContent()) ?? '')) throw new Error(`tag rate text "${await rate.textContent()}"`);

    // The heatmap without walls: every cell sees the 5 anchors.
    await tid(page, 'heatmap-toggle').check();
    const heat = tid(page, 'heatmap-layer');
    await waitFor('the heatmap to be drawn', async () => (await heat.getAttribute('data-ready')) === 'true', 15000);
    const openUnder = Number(await heat.getAttribute('data-under-four-los'));

    // A wall across the middle of the room, from below the anchors to above them.
    await tid(page, 'wall-draw').click();
    for (const p of [at(0.5, -0.02), at(0.5, 1.02)]) await page.mouse.click(p.x, p.y);
    await tid(page, 'wall-dialog-height').fill('4');
    await tid(page, 'wall-dialog-ok').click();
    const summary = tid(page, 'layout-summary');
    await waitFor('the summary to show 1 wall', async () => (await summary.getAttribute('data-walls')) === '1', 10000);
    const withWall = await waitFor('the API to list the wall', async () => ((await storedSite())?.walls?.length === 1 ? await storedSite() : null), 10000);
    if (withWall.walls[0].height_m !== 4 || withWall.walls[0].attenuation_db !== 6) throw new Error(`stored wall ${JSON.stringify(withWall.walls[0])}`);
    await waitFor('the wall on the map', async () => (await tid(page, 'site-wall').count()) === 1, 10000);
    await waitFor('the heatmap to lose LOS behind the wall', async () =>
      (await heat.getAttribute('data-ready')) === 'true' && Number(await heat.getAttribute('data-under-four-los')) > openUnder, 15000);

    // An obstacle: four corners and Enter.
    await tid(page, 'obstacle-draw').click();
    for (const p of [at(0.2, 0.2), at(0.35, 0.2), at(0.35, 0.4), at(0.2, 0.4)]) await page.mouse.click(p.x, p.y);
    await page.keyboard.press('Enter');
    await tid(page, 'obstacle-dialog-ok').click();
    await waitFor('the summary to show 1 obstacle', async () => (await summary.getAttribute('data-obstacles')) === '1', 10000);
    const both = await storedSite();
    if (both.walls?.length !== 1 || both.obstacles?.length !== 1 || both.obstacles[0].footprint.length !== 4) {
      throw new Error(`stored layout ${JSON.stringify({ walls: both.walls, obstacles: both.obstacles })}`);
    }
    await waitFor('the obstacle on the map', async () => (await tid(page, 'site-obstacle').count()) === 1, 10000);
    await this.screenshot(page, 'site-layout-drawn');

    // Removed again, one by one (later runs start without them).
    await tid(page, 'layout-remove').first().click();
    await waitFor('one item left', async () => (await tid(page, 'layout-item').count()) === 1, 10000);
    await tid(page, 'layout-remove').first().click();
    await waitFor('the summary to show none', async () =>
      (await summary.getAttribute('data-walls')) === '0' && (await summary.getAttribute('data-obstacles')) === '0', 10000);
    const cleared = await storedSite();
    if (cleared.walls?.length || cleared.obstacles?.length) throw new Error(`removal left ${JSON.stringify({ walls: cleared.walls, obstacles: cleared.obstacles })}`);
    await tid(page, 'heatmap-toggle').uncheck();
    Scenarios.assertNoErrors(page, 'the site layout tools');
  }

  /**
   * Calibrate page (issue 13) on a site of its own: the paper room WITHOUT --calibrated (survey at the
   * nominal 16385 ticks, boards with their true delays spread around it). A run started elsewhere
   * makes the page's start fail with the server's message shown; then the page starts a delays +
   * self-survey run, follows its progress, shows every anchor's proposed values against the survey
   * and the ellipses; the test accepts two anchors by their checkboxes and checks through the REST
   * API that exactly those changed (with history rows naming the run) in one new config revision
   * that every board acks.
   */
  async calibrateFromThePage() {
    // The earlier scenarios are done: close their pages (live streams, polls) so that a loaded
    // machine's browser and the shared uwbd's per-address connection limit do not starve this one.
    await this.close();
    this.pages = [];
    const own = new Site(this.site.paths, { calibrated: false, name: 'calib-' });
    try {
      const t0 = Date.now();
      await own.start();
      console.log(`  calibration site up in ${((Date.now() - t0) / 1000).toFixed(1)} s (uncalibrated boards)`);
      await this.calibrateOn(own);
    } finally {
      const stopped = await own.stop();
      for (const [name, r] of stopped) if (r && r.signal === 'SIGKILL') console.log(`  note: ${name} did not stop on SIGTERM`);
    }
  }

  async calibrateOn(site) {
    // The page asks for the latest run on opening (there is none yet: 404), and its start is refused
    // below (412); the browser logs both.
    const page = await this.loggedInPage('#/calibrate', site, [/status of 404 .*\/v1\/calibration\/runs\/0\b/, /status of 412/]);
    const { anchors: before } = await site.api('GET', '/v1/anchors');
    if (before.length !== 5) throw new Error(`expected 5 anchors, the API has ${before.length}`);
    await waitFor('5 initiator checkboxes', async () => (await tid(page, 'calib-initiator').count()) === 5, 15000);
    const cfg0 = await site.api('GET', '/v1/config/status');

    // A run started elsewhere (as uwbctl would): the page's start is refused and shows the server's words.
    const other = await site.api('POST', '/v1/calibration/runs', { rounds: 30, delays: true }); // ~3 s of ranging
    await tid(page, 'calib-start').click();
    const err = tid(page, 'calib-error');
    await err.waitFor({ state: 'visible', timeout: 10000 });
    const errText = (await err.textContent()).trim();
    if (!/calibration run \d+ is \w+/.test(errText) || !/HTTP 412/.test(errText)) throw new Error(`calib-error says "${errText}"`);
    await this.screenshot(page, 'calibrate-refused');
    await waitFor(`the other run ${other.run_id} to finish`, async () => {
      const r = await site.api('GET', `/v1/calibration/runs/${other.run_id}`);
      return /DONE|FAILED/.test(r.state);
    }, 40000, 300);
    await waitFor('the config back to the normal schedule, acked', async () => {
      const st = await site.api('GET', '/v1/config/status');
      return (st.boards ?? []).every((b) => b.up_to_date);
    }, 30000, 300);
    const versions0 = new Map((await site.api('GET', '/v1/anchors')).anchors.map((a) => [a.id, a.version]));

    // The page's own run: delays and a self-survey in the frame 0x02 (origin), 0x05 (+x), 0x03 (+y).
    await tid(page, 'calib-rounds').fill('10');
    await tid(page, 'calib-self-survey').check();
    await tid(page, 'calib-origin').selectOption('0x02');
    await tid(page, 'calib-plus-x').selectOption('0x05');
    await tid(page, 'calib-plus-y').selectOption('0x03');
    // Every state the progress element shows for the new run, recorded in the page (polling from
    // here can miss a 1 s run on a loaded machine).
    await page.evaluate((otherId) => {
      const el = document.querySelector('[data-testid="calib-progress"]');
      window.__calibStates = [];
      new MutationObserver(() => {
        const st = el.getAttribute('data-state');
        if (el.getAttribute('data-run-id') !== String(otherId) && window.__calibStates.at(-1) !== st) window.__calibStates.push(st);
      }).observe(el, { attributes: true });
    }, other.run_id);
    const tRun = Date.now();
    await tid(page, 'calib-start').click();
    const progress = tid(page, 'calib-progress');
    await waitFor('the run to finish on the page', async () => {
      const st = await progress.getAttribute('data-state');
      const runId = await progress.getAttribute('data-run-id');
      return runId !== String(other.run_id) && (st === 'done' || st === 'failed');
    }, 60000, 100);
    const seen = new Set(await page.evaluate(() => window.__calibStates));
    const runId = Number(await progress.getAttribute('data-run-id'));
    if (!(await err.isHidden())) throw new Error(`calib-error still shows "${await err.textContent()}"`);
    if (seen.has('failed')) throw new Error(`the run failed: ${await progress.textContent()}`);
    if (![...seen].some((s) => ['pushing', 'collecting', 'solving'].includes(s))) {
      throw new Error(`the page showed no progress before the result (states seen: ${[...seen].join(', ')})`);
    }
    console.log(`  run ${runId}: result on the page ${((Date.now() - tRun) / 1000).toFixed(1)} s after Start (states: ${[...seen].join(' > ')})`);
    const run = await site.api('GET', `/v1/calibration/runs/${runId}`);
    if (run.state !== 'CALIBRATION_STATE_DONE') throw new Error(`run ${runId}: ${run.state} ${run.message}`);

    // Every anchor in the table with today's and the proposed values, as the API has them.
    await tid(page, 'calib-table').waitFor({ state: 'visible', timeout: 10000 });
    const rows = await tid(page, 'calib-row').evaluateAll((els) => els.map((e) => ({
      id: e.getAttribute('data-anchor-id'),
      acceptable: e.getAttribute('data-acceptable') === 'true',
      delayNow: e.querySelector('[data-testid="calib-delay-current"]').textContent.trim(),
      delayProposed: e.querySelector('[data-testid="calib-delay-proposed"]').textContent.trim(),
      posNow: e.querySelector('[data-testid="calib-pos-current"]').textContent.trim(),
      posProposed: e.querySelector('[data-testid="calib-pos-proposed"]').textContent.trim(),
    })));
    if (rows.length !== 5 || run.anchors.length !== 5) throw new Error(`${rows.length} rows, ${run.anchors.length} anchors in the result`);
    let moved = 0;
    for (const a of run.anchors) {
      const r = rows.find((x) => x.id === a.anchor_id);
      if (!r) throw new Error(`anchor ${a.anchor_id} has no row`);
      const p3 = (x, y, z) => `${x.toFixed(3)}, ${y.toFixed(3)}, ${z.toFixed(3)}`;
      if (r.delayNow !== String(a.antenna_delay_ticks) || r.delayNow !== '16385') throw new Error(`row ${a.anchor_id} delay now "${r.delayNow}", API ${a.antenna_delay_ticks}`);
      if (a.delay_estimated && r.delayProposed !== String(a.proposed_delay_ticks)) throw new Error(`row ${a.anchor_id} proposed "${r.delayProposed}", API ${a.proposed_delay_ticks}`);
      if (r.posNow !== p3(a.x_m, a.y_m, a.z_m)) throw new Error(`row ${a.anchor_id} position now "${r.posNow}"`);
      if (a.position_estimated && r.posProposed !== p3(a.proposed_x_m, a.proposed_y_m, a.proposed_z_m)) throw new Error(`row ${a.anchor_id} proposed position "${r.posProposed}"`);
      if (Math.abs(a.proposed_delay_ticks - a.antenna_delay_ticks) >= 2) moved++;
      if (r.acceptable !== a.acceptable) throw new Error(`row ${a.anchor_id} acceptable ${r.acceptable}, API ${a.acceptable}`);
    }
    if (moved < 3) throw new Error(`only ${moved} of 5 anchors have a proposed delay 2+ ticks from the nominal: no spread calibrated?`);

    // Ellipses: one per anchor whose proposed position has a horizontal variance, drawn with a size.
    const withSigma = run.anchors.filter((a) => a.position_estimated && (a.sigma_x_m > 0 || a.sigma_y_m > 0)).map((a) => a.anchor_id).sort();
    const ellipses = await tid(page, 'calib-ellipse').evaluateAll((els) => els.map((e) => {
      const b = e.getBoundingClientRect();
      return { id: e.getAttribute('data-anchor-id'), d: e.getAttribute('d') ?? '', w: b.width, h: b.height };
    }));
    const drawn = ellipses.filter((e) => e.d.length > 10 && Math.max(e.w, e.h) > 1).map((e) => e.id).sort();
    if (withSigma.length < 3 || JSON.stringify(drawn) !== JSON.stringify(withSigma)) {
      throw new Error(`ellipses drawn for [${drawn}], anchors with a position sigma [${withSigma}]`);
    }
    await this.screenshot(page, 'calibrate-result');
    await tid(page, 'calib-map').screenshot({ path: join(this.artifacts, `${String(++this.shot).padStart(2, '0')}-calibrate-map.png`) });

    // Nothing changed before the accept.
    for (const a of (await site.api('GET', '/v1/anchors')).anchors) {
      if (a.version !== versions0.get(a.id)) throw new Error(`anchor ${a.id} changed before the accept (${versions0.get(a.id)} -> ${a.version})`);
    }

    // Accept two anchors by their checkboxes.
    const pick = run.anchors.filter((a) => a.acceptable).map((a) => a.anchor_id).slice(0, 2);
    if (pick.length !== 2) throw new Error(`fewer than 2 acceptable anchors: ${JSON.stringify(run.anchors.map((a) => [a.anchor_id, a.flags]))}`);
    for (const id of pick) await page.locator(`[data-testid="calib-accept-check"][data-anchor-id="${id}"]`).check();
    await tid(page, 'calib-accept').click();
    await tid(page, 'calib-accept-confirm').waitFor({ state: 'visible', timeout: 5000 });
    await tid(page, 'calib-accept-yes').click();
    const acceptedEl = tid(page, 'calib-accepted');
    await acceptedEl.waitFor({ state: 'visible', timeout: 15000 });
    const revision = BigInt(await acceptedEl.getAttribute('data-revision'));
    if ((await acceptedEl.getAttribute('data-anchors')) !== pick.join(',')) throw new Error(`the page says accepted ${await acceptedEl.getAttribute('data-anchors')}, asked ${pick}`);

    // Exactly those anchors changed, to the proposed values, with a history row naming the run.
    const after = (await site.api('GET', '/v1/anchors')).anchors;
    for (const a of after) {
      const r = run.anchors.find((x) => x.anchor_id === a.id);
      const v0 = BigInt(versions0.get(a.id));
      if (pick.includes(a.id)) {
        if (BigInt(a.version) !== v0 + 1n) throw new Error(`accepted anchor ${a.id}: version ${v0} -> ${a.version}`);
        if (a.antenna_delay_ticks !== r.proposed_delay_ticks) throw new Error(`anchor ${a.id}: delay ${a.antenna_delay_ticks}, proposed ${r.proposed_delay_ticks}`);
        if (Math.abs(a.x_m - r.proposed_x_m) > 1e-9 || Math.abs(a.y_m - r.proposed_y_m) > 1e-9) throw new Error(`anchor ${a.id}: position not the proposed one`);
        const { entries = [] } = await site.api('GET', `/v1/anchors/${encodeURIComponent(a.id)}/history`);
        const last = entries[entries.length - 1];
        if (!last || !last.who.includes(`(calibration run ${runId})`)) throw new Error(`anchor ${a.id}: last history entry ${JSON.stringify(last)}`);
        const ch = JSON.parse(last.changes_json);
        if (ch.antenna_delay_ticks?.old !== 16385 || ch.antenna_delay_ticks?.new !== r.proposed_delay_ticks) throw new Error(`anchor ${a.id}: history changes ${last.changes_json}`);
      } else if (BigInt(a.version) !== v0 || a.antenna_delay_ticks !== 16385) {
        throw new Error(`anchor ${a.id} was not accepted but changed (version ${v0} -> ${a.version}, delay ${a.antenna_delay_ticks})`);
      }
    }

    // One new config revision, and every board acks it (the ack panel and the API agree).
    const cfg = await site.api('GET', '/v1/config/status');
    if (!(revision > BigInt(cfg0.latest_revision)) || BigInt(cfg.latest_revision) !== revision) {
      throw new Error(`accepted revision ${revision}, before ${cfg0.latest_revision}, latest now ${cfg.latest_revision}`);
    }
    const status = tid(page, 'ack-status');
    await waitFor(`ack-status for revision ${revision}`, async () => (await status.getAttribute('data-revision')) === String(revision), 10000);
    await waitFor(`every board to ack revision ${revision}`, async () => {
      const acks = await tid(page, 'ack-board').evaluateAll((els) => els.map((e) => [e.getAttribute('data-device-id'), e.getAttribute('data-acked')]));
      const acked = new Set(acks.filter(([, v]) => v === 'true').map(([id]) => id));
      return site.siteDevices.every((b) => acked.has(b));
    }, 30000, 300);
    const rowStates = await tid(page, 'calib-row').evaluateAll((els) => els.filter((e) => e.getAttribute('data-accepted') === 'true').map((e) => e.getAttribute('data-anchor-id')));
    if (rowStates.sort().join(',') !== [...pick].sort().join(',')) throw new Error(`rows marked accepted: ${rowStates}`);
    await this.screenshot(page, 'calibrate-accepted');

    // The kept runs: this one first (2 accepted), the one started through the API before it; opening
    // the older one shows its result, read-only (uwbd accepts only the latest run).
    const otherId = other.run_id;
    await waitFor('the runs list with both runs, this one accepted', async () => {
      const listed = await tid(page, 'calib-run-row').evaluateAll((els) => els.map((e) => e.getAttribute('data-run-id')));
      const firstAccepted = await page.locator(`[data-testid="calib-run-row"][data-run-id="${runId}"] td:nth-of-type(6)`).textContent().catch(() => '');
      return listed[0] === String(runId) && listed.includes(String(otherId)) && firstAccepted.trim() === '2';
    }, 10000, 300);
    await page.locator(`[data-testid="calib-run-open"][data-run-id="${otherId}"]`).click();
    await waitFor(`the page to show run ${otherId}`, async () => (await progress.getAttribute('data-run-id')) === String(otherId), 10000);
    if ((await site.api('GET', `/v1/calibration/runs/${otherId}`)).state === 'CALIBRATION_STATE_DONE') {
      await waitFor(`run ${otherId}'s table`, async () => (await tid(page, 'calib-table').getAttribute('data-run-id').catch(() => '')) === String(otherId), 10000);
      if (!(await tid(page, 'calib-accept-all').isDisabled())) throw new Error(`older run ${otherId}: accept-all is enabled`);
      await tid(page, 'calib-older').waitFor({ state: 'visible', timeout: 5000 });
    }
    await this.screenshot(page, 'calibrate-older-run');
    Scenarios.assertNoErrors(page, 'the calibrate page');
  }

  /**
   * Firmware (issue 14) on a site of its own whose uwbd and boards trust a release key made here
   * with `uwbctl firmware keygen`: the page uploads an image signed by another key (refused, the
   * server's reason shown as it is) and a good one (in the table as the API lists it), refuses a
   * rollout form with bad waves before asking the server, makes a rollout of every hardware-1 board
   * in waves "1, 100%", pauses it while the first board downloads (the board gets to ready and is
   * not applied while paused), resumes it, and follows it over the event stream to completed with
   * every board on 0.2.0; the buttons follow the state (abort disabled at the end); a second rollout
   * made paused is aborted from the page. The Devices
   * page shows the new version and the OTA state.
   */
  async firmwareFromThePage() {
    await this.close();
    this.pages = [];
    const { uwbctl } = this.site.paths;
    if (!uwbctl || !existsSync(uwbctl)) throw new Error(`uwbctl not found at ${uwbctl} (--uwbctl; build the uwbctl target)`);
    const dir = mkdtempSync(join(tmpdir(), 'uwb-e2e-fw-'));
    const ctl = (...args) => {
      const r = spawnSync(uwbctl, args, { encoding: 'utf8' });
      if (r.status !== 0) throw new Error(`uwbctl ${args.join(' ')} failed (${r.status}): ${r.stderr}${r.stdout}`);
      return r.stdout;
    };
    let own = null;
    try {
      const key = join(dir, 'release');
      const stranger = join(dir, 'stranger');
      ctl('firmware', 'keygen', '--out', key);
      ctl('firmware', 'keygen', '--out', stranger);
      // 24 KiB: at 4 KiB/s per board a download takes ~6 s, time enough to pause in.
      const payload = Buffer.alloc(24 * 1024, 0);
      for (let i = 0; i < payload.length; i++) payload[i] = 97 + (i % 26);
      payload.write('uwb-rtls 0.2.0 e2e ');
      writeFileSync(join(dir, 'app.bin'), payload);
      const good = join(dir, 'app-0.2.0.uwbi');
      const bad = join(dir, 'app-stranger.uwbi');
      ctl('firmware', 'sign', '--key', key, '--version', '0.2.0', '--hardware-revision', '1', join(dir, 'app.bin'), good);
      ctl('firmware', 'sign', '--key', stranger, '--version', '0.2.0', '--hardware-revision', '1', join(dir, 'app.bin'), bad);
      own = new Site(this.site.paths, {
        name: 'fw-',
        uwbdArgs: ['--ota-release-keys', `${key}.pub`, '--ota-board-rate-bytes-per-s', '4096'],
        simArgs: ['--release-key', `${key}.pub`, '--ota-health-check-s', '3'],
      });
      const t0 = Date.now();
      await own.start();
      console.log(`  firmware site up in ${((Date.now() - t0) / 1000).toFixed(1)} s`);
      await this.firmwareOn(own, { good, bad });
    } finally {
      if (own) {
        const stopped = await own.stop();
        for (const [name, r] of stopped) if (r && r.signal === 'SIGKILL') console.log(`  note: ${name} did not stop on SIGTERM`);
      }
      rmSync(dir, { recursive: true, force: true });
    }
  }

  async firmwareOn(site, { good, bad }) {
    const page = await this.loggedInPage('#/firmware', site, [/status of 400/, /status of 412/]);
    const { devices: before = [] } = await site.api('GET', '/v1/devices');
    const boards = before.filter((d) => site.siteDevices.includes(d.id));
    if (boards.some((d) => d.firmware_version !== '0.1.0')) throw new Error(`boards not on 0.1.0: ${boards.map((d) => d.firmware_version)}`);

    // An image by an untrusted key: the server's refusal, word for word (the same upload over the API).
    const refusal = await fetch(`${site.baseUrl}v1/firmware`, {
      method: 'POST', headers: { Authorization: `Bearer ${site.token}`, 'Content-Type': 'application/octet-stream' }, body: readFileSync(bad),
    });
    const refusalMessage = (await refusal.json()).message;
    if (refusal.status !== 400 || !/^firmware image refused: .*trusted release key/.test(refusalMessage)) throw new Error(`API refusal ${refusal.status} "${refusalMessage}"`);
    await tid(page, 'fw-upload').setInputFiles(bad);
    const upErr = tid(page, 'fw-error');
    await upErr.waitFor({ state: 'visible', timeout: 10000 });
    const shown = (await upErr.textContent()).trim();
    if (!shown.startsWith(refusalMessage + ' (POST /v1/firmware: HTTP 400')) throw new Error(`upload error shows "${shown}", the server said "${refusalMessage}"`);

    // The good image: one row, as the API lists it; the refused one was not kept.
    await tid(page, 'fw-upload').setInputFiles(good);
    await waitFor('the image row', async () => (await tid(page, 'fw-image-row').count()) === 1, 10000);
    if (!(await upErr.isHidden())) throw new Error(`upload error still shows "${await upErr.textContent()}"`);
    const { images = [] } = await site.api('GET', '/v1/firmware');
    if (images.length !== 1) throw new Error(`${images.length} images in the repository`);
    const image = images[0];
    const rowText = (await tid(page, 'fw-image-row').textContent()) ?? '';
    const row = tid(page, 'fw-image-row');
    if ((await row.getAttribute('data-image-id')) !== String(image.id) || (await row.getAttribute('data-version')) !== '0.2.0' ||
        !rowText.includes(image.signer_key_id) || image.signer_key_id.length !== 16) {
      throw new Error(`image row "${rowText}" vs ${JSON.stringify(image)}`);
    }
    if ((await tid(page, 'ro-image').inputValue()) !== String(image.id)) throw new Error('the new image is not chosen in the rollout form');
    await this.screenshot(page, 'firmware-uploaded');

    // The form: bad waves are refused on the page, nothing is made.
    await tid(page, 'ro-target-kind').selectOption('hardware_revision');
    await tid(page, 'ro-hw').fill('1');
    await tid(page, 'ro-waves').fill('10%, 5%');
    await tid(page, 'ro-create').click();
    const roErr = tid(page, 'ro-error');
    await roErr.waitFor({ state: 'visible', timeout: 5000 });
    const roText = (await roErr.textContent()).trim();
    if (roText !== 'Waves: waves[1] "5%": percentages are cumulative and must grow') throw new Error(`ro-error says "${roText}"`);
    if (((await site.api('GET', '/v1/rollouts')).rollouts ?? []).length !== 0) throw new Error('a rollout was made from a refused form');

    // A second page whose rollout event stream is refused (its WebSocket to /v1/rollouts:watch closes
    // at once, the position stream is left alone): it follows the same rollout by polling.
    const poller = await newPage(this.browser);
    this.pages.push(poller);
    await poller.context().addInitScript((token) => {
      localStorage.setItem('uwb.token', token);
      const Real = window.WebSocket;
      window.WebSocket = class extends Real {
        constructor(url, protocols) {
          super(String(url).includes('/v1/rollouts:watch') ? String(url).replace('/v1/rollouts:watch', '/v1/no-such-stream') : url, protocols);
        }
      };
    }, site.token);
    poller.allowed.push(/no-such-stream/, /status of 404/);
    await poller.goto(site.baseUrl + '#/firmware');
    await waitFor('the second page polling', async () => (await tid(poller, 'rollouts-live').getAttribute('data-state')) === 'connecting', 10000);
    // It watches the Devices page first: every OTA text each board shows, recorded in the page.
    await tid(poller, 'nav-devices').click();
    await waitFor('the device rows', async () => (await tid(poller, 'device-row').count()) === boards.length, 10000);
    await poller.evaluate(() => {
      window.__otaTexts = {};
      const note = () => {
        for (const row of document.querySelectorAll('[data-testid="device-row"]')) {
          const id = row.getAttribute('data-device-id');
          const t = row.querySelector('[data-testid="device-ota"]').textContent.trim();
          const l = (window.__otaTexts[id] ??= []);
          if (l.at(-1) !== t) l.push(t);
        }
      };
      note();
      new MutationObserver(note).observe(document.querySelector('[data-testid="devices-table"]'), { childList: true, subtree: true, characterData: true });
    });

    // Every state the card shows, recorded in the page.
    await page.evaluate(() => {
      window.__rolloutStates = [];
      const note = () => {
        const el = document.querySelector('[data-testid="rollout"]');
        const st = el?.getAttribute('data-state');
        if (st && window.__rolloutStates.at(-1) !== st) window.__rolloutStates.push(st);
      };
      new MutationObserver(note).observe(document.querySelector('[data-testid="fw-rollouts"]'), { attributes: true, childList: true, subtree: true });
    });
    await tid(page, 'ro-waves').fill('1, 100%');
    await tid(page, 'ro-max-failure').fill('0');
    await tid(page, 'ro-max-anchors-down').fill('2');
    const tCreate = Date.now();
    await tid(page, 'ro-create').click();
    const card = tid(page, 'rollout');
    await waitFor('the rollout card', async () => (await card.count()) === 1, 10000, 50);
    if (!(await roErr.isHidden())) throw new Error(`ro-error shows "${await roErr.textContent()}"`);
    const id = Number(await card.getAttribute('data-rollout-id'));
    const buttons = async () => ({
      pause: await card.getByTestId('rollout-pause').isEnabled(),
      resume: await card.getByTestId('rollout-resume').isEnabled(),
      abort: await card.getByTestId('rollout-abort').isEnabled(),
    });
    const expectButtons = async (want, when) => {
      const got = await buttons();
      if (JSON.stringify(got) !== JSON.stringify(want)) throw new Error(`${when}: buttons ${JSON.stringify(got)}, expected ${JSON.stringify(want)}`);
    };
    await waitFor('the rollout running on the page', async () => (await card.getAttribute('data-state')) === 'running', 5000, 50);
    await expectButtons({ pause: true, resume: false, abort: true }, 'running');
    const made = await site.api('GET', `/v1/rollouts/${id}`);
    if (made.boards.length !== boards.length || made.target.hardware_revision !== '1' || made.waves !== '1,100%' || made.max_failure_ratio !== 0) {
      throw new Error(`rollout ${id} as made: ${JSON.stringify({ ...made, boards: made.boards.length })}`);
    }

    // Updates are made in place: the card and a board row stay the same elements to the end.
    await waitFor('the board rows', async () => (await card.getByTestId('rollout-board').count()) === boards.length, 5000, 50);
    await page.evaluate(() => {
      document.querySelector('[data-testid="rollout"]').__kept = true;
      document.querySelector('[data-testid="rollout-board"]').__kept = true;
    });

    // Pause while the first wave's board downloads.
    await card.getByTestId('rollout-pause').click();
    await waitFor('the rollout paused on the page', async () => (await card.getAttribute('data-state')) === 'paused', 5000, 50);
    await expectButtons({ pause: false, resume: true, abort: true }, 'paused');
    const paused = await site.api('GET', `/v1/rollouts/${id}`);
    if (paused.state !== 'ROLLOUT_STATE_PAUSED') throw new Error(`API state ${paused.state} after the page's pause`);
    const pastReady = (l) => l.filter((b) => /APPLYING|TRIAL|SUCCEEDED/.test(b.state));
    if (pastReady(paused.boards).length) throw new Error(`paused ${((Date.now() - tCreate) / 1000).toFixed(1)} s after create, too late: ${JSON.stringify(pastReady(paused.boards))}`);
    // The download goes on to ready (the page shows it live), and nothing is applied while paused.
    const boardRows = card.getByTestId('rollout-board');
    await waitFor('a board ready on the page while paused', async () =>
      (await boardRows.evaluateAll((els) => els.map((e) => e.getAttribute('data-state')))).includes('ready'), 30000, 100);
    await sleep(1500);
    const held = await site.api('GET', `/v1/rollouts/${id}`);
    if (held.state !== 'ROLLOUT_STATE_PAUSED' || pastReady(held.boards).length) throw new Error(`while paused: ${held.state}, ${JSON.stringify(pastReady(held.boards))}`);
    if ((await tid(page, 'rollouts-live').getAttribute('data-state')) !== 'open') throw new Error('the rollout event stream is not open');
    // The image is in use: its delete is refused with the server's reason, and it stays.
    await tid(page, 'fw-image-delete').click();
    await tid(page, 'fw-delete-confirm').waitFor({ state: 'visible', timeout: 5000 });
    await tid(page, 'fw-delete-yes').click();
    await upErr.waitFor({ state: 'visible', timeout: 10000 });
    const delText = (await upErr.textContent()).trim();
    if (!delText.includes(`(DELETE /v1/firmware/${image.id}: HTTP 412 FAILED_PRECONDITION)`) || !/rollout/.test(delText)) throw new Error(`delete refusal shows "${delText}"`);
    if ((await tid(page, 'fw-image-row').count()) !== 1 || ((await site.api('GET', '/v1/firmware')).images ?? []).length !== 1) throw new Error('the image in use was deleted');
    await this.screenshot(page, 'firmware-paused');
    // The board that is ready, on the polling page's Devices page: its OTA state as the API reports it.
    const readyBoard = held.boards.find((b) => b.state === 'BOARD_ROLLOUT_STATE_READY').board_id;
    const readyOta = (await site.api('GET', `/v1/devices/${readyBoard}`)).ota;
    const readyCell = poller.locator(`[data-testid="device-row"][data-device-id="${readyBoard}"] [data-testid="device-ota"]`);
    const wantReady = readyOta ? `ready ${readyOta.image_version}` : '—';
    if (readyOta && readyOta.state !== 'DEVICE_OTA_STATE_READY') throw new Error(`board ${readyBoard} is ready in the rollout, its OTA state ${JSON.stringify(readyOta)}`);
    await waitFor(`the Devices page to show "${wantReady}" for ${readyBoard}`, async () => (await readyCell.textContent()).trim() === wantReady, 10000, 200);
    const seenOta = (await poller.evaluate(() => window.__otaTexts))[readyBoard] ?? [];
    console.log(`  devices page up to the pause: ${readyBoard} OTA ${seenOta.map((t) => `"${t}"`).join(' > ')}`);
    if (readyOta && !seenOta.some((t) => /^downloading \d+ %$/.test(t))) throw new Error(`the Devices page never showed ${readyBoard} downloading in percent: ${seenOta}`);
    await tid(poller, 'nav-firmware').click();

    // Resume: the rollout goes on to completed, every board on 0.2.0.
    await card.getByTestId('rollout-resume').click();
    await waitFor('the rollout running again', async () => /running|completed/.test(await card.getAttribute('data-state')), 5000, 50);
    await waitFor('the rollout completed on the page', async () => (await card.getAttribute('data-state')) === 'completed', 60000, 200);
    console.log(`  rollout ${id}: completed on the page ${((Date.now() - tCreate) / 1000).toFixed(1)} s after create (states: ${(await page.evaluate(() => window.__rolloutStates)).join(' > ')})`);
    await expectButtons({ pause: false, resume: false, abort: false }, 'completed');
    const states = await page.evaluate(() => window.__rolloutStates);
    if (states.join(',') !== 'running,paused,running,completed') throw new Error(`the card went through ${states.join(' > ')}`);
    const done = await site.api('GET', `/v1/rollouts/${id}`);
    if (done.state !== 'ROLLOUT_STATE_COMPLETED') throw new Error(`API state ${done.state}`);
    await waitFor('every board succeeded on the page', async () => {
      const rows = await boardRows.evaluateAll((els) => els.map((e) => [e.getAttribute('data-board-id'), e.getAttribute('data-state')]));
      return rows.length === done.boards.length && rows.every(([, st]) => st === 'succeeded');
    }, 5000, 100);
    const waves = await card.getByTestId('rollout-wave').evaluateAll((els) => els.map((e) => ({ ...e.dataset })));
    if (waves.length !== 2 || waves[0].boards !== '1' || waves.some((w) => w.finished !== 'true' || w.succeeded !== w.boards) ||
        waves.reduce((n, w) => n + Number(w.boards), 0) !== boards.length) {
      throw new Error(`wave progress on the page: ${JSON.stringify(waves)}`);
    }
    const kept = await page.evaluate(() => [document.querySelector('[data-testid="rollout"]').__kept, document.querySelector('[data-testid="rollout-board"]').__kept]);
    if (!kept[0] || !kept[1]) throw new Error(`the rollout card or board row was re-made during the rollout (kept: ${kept})`);
    await this.screenshot(page, 'firmware-completed');
    // The polling page got there too, without its event stream.
    const pollCard = tid(poller, 'rollout');
    await waitFor('the polling page to show the rollout completed', async () => (await pollCard.getAttribute('data-state')) === 'completed', 5000, 100);
    const polled = await pollCard.getByTestId('rollout-board').evaluateAll((els) => els.map((e) => e.getAttribute('data-state')));
    if (polled.length !== boards.length || polled.some((st) => st !== 'succeeded')) throw new Error(`the polling page shows boards ${polled}`);
    if ((await tid(poller, 'rollouts-live').getAttribute('data-state')) !== 'connecting') throw new Error('the polling page has an open event stream');
    Scenarios.assertNoErrors(poller, 'the polling firmware page');
    await poller.context().close();
    this.pages = this.pages.filter((p) => p !== poller);

    // A second rollout made paused (pending: every button enabled), then aborted after the confirmation.
    await tid(page, 'ro-paused').check();
    await tid(page, 'ro-create').click();
    const second = page.locator(`[data-testid="rollout"][data-rollout-id="${id + 1}"]`);
    await waitFor(`rollout ${id + 1} pending on the page`, async () => (await second.count()) === 1 && (await second.getAttribute('data-state')) === 'pending', 10000, 50);
    if ((await tid(page, 'rollout').first().getAttribute('data-rollout-id')) !== String(id + 1)) throw new Error('the newest rollout is not on top');
    const secondButtons = async () => Promise.all(['rollout-pause', 'rollout-resume', 'rollout-abort'].map((b) => second.getByTestId(b).isEnabled()));
    if ((await secondButtons()).join() !== 'true,true,true') throw new Error(`pending: buttons ${await secondButtons()}`);
    await second.getByTestId('rollout-abort').click();
    await tid(page, 'rollout-abort-confirm').waitFor({ state: 'visible', timeout: 5000 });
    await tid(page, 'rollout-abort-yes').click();
    await waitFor(`rollout ${id + 1} aborted on the page`, async () => (await second.getAttribute('data-state')) === 'aborted', 10000, 50);
    if ((await secondButtons()).join() !== 'false,false,false') throw new Error(`aborted: buttons ${await secondButtons()}`);
    const aborted = await site.api('GET', `/v1/rollouts/${id + 1}`);
    if (aborted.state !== 'ROLLOUT_STATE_ABORTED' || !/aborted by/.test(aborted.reason)) throw new Error(`rollout ${id + 1}: ${aborted.state} "${aborted.reason}"`);
    if (!(await second.getByTestId('rollout-reason').textContent()).includes(aborted.reason)) throw new Error('the abort reason is not shown');

    // The Devices page: every board on 0.2.0, and its OTA state as the API has it ("—" without one).
    await tid(page, 'nav-devices').click();
    await waitFor('every board on 0.2.0 on the Devices page', async () => {
      const v = await tid(page, 'device-row').evaluateAll((els) => els.map((e) => e.querySelector('[data-version]')?.getAttribute('data-version')));
      return v.length === boards.length && v.every((x) => x === '0.2.0');
    }, 20000, 300);
    const { devices: after = [] } = await site.api('GET', '/v1/devices');
    await sleep(3500); // one devices refresh after the API read
    for (const d of after) {
      const cell = page.locator(`[data-testid="device-row"][data-device-id="${d.id}"] [data-testid="device-ota"]`);
      const text = (await cell.textContent()).trim();
      if (!d.ota) {
        if (text !== '—') throw new Error(`board ${d.id} has no OTA state in the API but the page shows "${text}"`);
      } else if (d.ota.state !== 'DEVICE_OTA_STATE_APPLIED' || text !== `applied ${d.ota.image_version}` || d.ota.running_version !== '0.2.0') {
        throw new Error(`board ${d.id}: OTA ${JSON.stringify(d.ota)}, the page shows "${text}"`);
      }
    }
    console.log(`  devices page OTA column: ${after.filter((d) => d.ota).length} of ${after.length} boards report an OTA state`);
    await this.screenshot(page, 'firmware-devices');
    Scenarios.assertNoErrors(page, 'the firmware page');
    await page.context().close();
    this.pages = this.pages.filter((p) => p !== page);
  }

  async close() {
    for (const p of this.pages) await p.context().close().catch(() => {});
  }
}

/** The scenarios in order: [name, method, options]; ownSite: the scenario starts a site of its own. */
export const ORDER = [
  ['login (wrong token shows the server message, right token opens the map)', 'login'],
  ['map: the five anchors and a moving tag', 'mapShowsAnchorsAndMovingTag'],
  ['heatmap: toggled on and rendered', 'heatmap'],
  ['survey: an edit is acked by every board', 'surveyEditIsAckedByEveryBoard'],
  ['devices: a pending board is approved', 'approvePendingBoard'],
  ['diagnostics: the tag page has its charts', 'diagnostics'],
  ['tablet, keyboard only: log in and reach the devices page', 'keyboardOnTablet'],
  ['map: site bounds drawn, stored, height set, a crossing polygon refused, cleared', 'siteBounds'],
  ['map: a wall and an obstacle drawn, stored, LOS-aware heatmap, tag rates shown, removed', 'siteLayout'],
  ['calibrate: a run from the page on uncalibrated boards, two anchors accepted, acked', 'calibrateFromThePage', { ownSite: true }],
  ['firmware: images uploaded from the page, a rollout made, paused, resumed, completed; versions on the devices page', 'firmwareFromThePage', { ownSite: true }],
];
