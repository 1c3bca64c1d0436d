// The application shell: login state, navigation, data loading and polling, the live stream, and
// switching between the views by hash route. Main thread only.
import { ApiClient, ApiError } from './api/client';
import type { Anchor, Device, ListResult, Site, SettingsResponse } from './api/types';
import { parseRoute, type Route } from './router';
import { RENDER_MIN_INTERVAL_MS, Store } from './store';
import { FrameBatcher, latestPerTag } from './stream/batch';
import { PositionStream, watchUrl, type ConnState } from './stream/ws';
import type { PositionUpdate } from './api/types';
import { deviceHex, deviceShort } from './api/json';
import { AckPanel } from './ui/ack-panel';
import { h } from './ui/dom';
import { mountToasts, toast } from './ui/toast';
import { LoginView } from './views/login';
import { MapView } from './views/map';
import { SurveyView } from './views/survey';
import { CalibrateView } from './views/calibrate';
import { DevicesView } from './views/devices';
import { FirmwareView } from './views/firmware';
import { DiagnosticsView } from './views/diagnostics';

export const TOKEN_KEY = 'uwb.token';

export interface View {
  readonly el: HTMLElement;
  show(route: Route): void;
  hide(): void;
}

export class App {
  readonly store = new Store();
  readonly api: ApiClient;
  readonly ack: AckPanel;
  private stream: PositionStream;
  private batcher: FrameBatcher<PositionUpdate>;
  private views: Record<'login' | 'map' | 'survey' | 'calibrate' | 'devices' | 'firmware' | 'diagnostics', View>;
  private current: View | null = null;
  private polls: Array<ReturnType<typeof setInterval>> = [];
  private readonly header: HTMLElement;
  private readonly connEl: HTMLElement;
  private loggedIn = false;

  constructor(root: HTMLElement) {
    this.store.token = localStorage.getItem(TOKEN_KEY);
    this.api = new ApiClient(() => this.store.token);
    this.ack = new AckPanel(this.api, (id) => this.boardLabel(id));
    this.batcher = new FrameBatcher<PositionUpdate>(
      (cb) => requestAnimationFrame(cb),
      (batch) => this.store.tagsChanged.emit(new Set(latestPerTag(batch).keys())),
      RENDER_MIN_INTERVAL_MS,
    );
    this.stream = new PositionStream(() => watchUrl(location, this.store.token ?? ''), {
      onUpdate: (u) => {
        this.store.ingest(u);
        this.batcher.push(u);
      },
      onState: (s, detail) => this.setConn(s, detail),
      onMalformed: (m) => {
        this.store.stats.malformed++;
        this.store.stats.lastMalformed = m;
      },
      onRefused: () => this.checkToken(),
    });

    this.connEl = h('span', { testid: 'conn-state', 'data-state': 'closed', class: 'conn', role: 'status' }, 'closed');
    const nav = (id: string, hash: string, label: string) =>
      h('a', { href: hash, testid: id, class: 'nav-link', 'data-route': hash.slice(2) }, label);
    const logout = h('button', { type: 'button', testid: 'logout', class: 'secondary' }, 'Log out');
    logout.addEventListener('click', () => this.logout(''));
    this.header = h(
      'header',
      { class: 'top' },
      h('span', { class: 'brand' }, 'uwb-rtls'),
      h('nav', { 'aria-label': 'Main' },
        nav('nav-map', '#/map', 'Map'),
        nav('nav-survey', '#/survey', 'Survey'),
        nav('nav-calibrate', '#/calibrate', 'Calibrate'),
        nav('nav-devices', '#/devices', 'Devices'),
        nav('nav-firmware', '#/firmware', 'Firmware'),
        nav('nav-diagnostics', '#/diagnostics', 'Diagnostics')),
      h('span', { class: 'spacer' }),
      this.connEl,
      logout,
    );
    const main = h('main', { id: 'main' });
    this.views = {
      login: new LoginView(this),
      map: new MapView(this),
      survey: new SurveyView(this),
      calibrate: new CalibrateView(this),
      devices: new DevicesView(this),
      firmware: new FirmwareView(this),
      diagnostics: new DiagnosticsView(this),
    };
    for (const v of Object.values(this.views)) {
      v.el.hidden = true;
      main.append(v.el);
    }
    root.append(this.header, this.ack.el, main);
    mountToasts(root);
    window.addEventListener('hashchange', () => this.route());
  }

  start(): void {
    if (this.store.token) this.onLogin();
    this.route();
  }

  private route(): void {
    const r = parseRoute(location.hash);
    if (!this.store.token) {
      // another tab (or a test) may have stored a token since this page loaded
      const stored = localStorage.getItem(TOKEN_KEY);
      if (stored) {
        this.store.token = stored;
        this.onLogin();
      }
    }
    if (!this.store.token && r.name !== 'login') {
      location.replace('#/login');
      return;
    }
    const next = this.views[r.name];
    if (this.current && this.current !== next) {
      this.current.hide();
      this.current.el.hidden = true;
    }
    this.header.hidden = r.name === 'login';
    this.ack.el.hidden = r.name === 'login' || this.ack.el.hidden;
    for (const a of this.header.querySelectorAll<HTMLAnchorElement>('a.nav-link'))
      if (a.dataset.route === r.name) a.setAttribute('aria-current', 'page');
      else a.removeAttribute('aria-current');
    this.current = next;
    next.el.hidden = false;
    next.show(r);
  }

  /** The token checked: keep it, load the site and open the stream. */
  login(token: string): void {
    this.store.token = token;
    localStorage.setItem(TOKEN_KEY, token);
    this.onLogin();
    location.hash = '#/map';
  }

  private onLogin(): void {
    if (this.loggedIn) return;
    this.loggedIn = true;
    void this.reloadAll();
    this.stream.start();
    this.polls.push(setInterval(() => void this.reloadDevices(), 3000));
    this.polls.push(setInterval(() => void this.reloadAnchors(), 5000));
    this.polls.push(setInterval(() => void this.reloadSettings(), 15000));
  }

  logout(message: string): void {
    this.loggedIn = false;
    this.stream.stop();
    this.ack.stop();
    for (const p of this.polls) clearInterval(p);
    this.polls = [];
    this.store.token = null;
    localStorage.removeItem(TOKEN_KEY);
    (this.views.login as LoginView).setMessage(message);
    location.hash = '#/login';
  }

  /** After the stream was refused: is the token still good? A 401 logs out (no reconnect). */
  private async checkToken(): Promise<boolean> {
    try {
      await this.api.get('/v1/sites');
      return true;
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) {
        this.logout(e.message);
        return false;
      }
      return true;
    }
  }

  private setConn(s: ConnState, detail: string): void {
    this.store.conn = s;
    this.store.connDetail = detail;
    this.store.stats.reconnects = this.stream.reconnects;
    this.connEl.dataset.state = s;
    this.connEl.textContent = s === 'open' ? 'live' : s === 'connecting' ? 'connecting…' : 'offline';
    this.connEl.title = detail;
    this.store.connChanged.emit();
  }

  /** Wraps a load: a 401 logs out with the server's message, other errors become a toast once. */
  private async guarded<T>(what: string, fn: () => Promise<T>): Promise<T | undefined> {
    try {
      return await fn();
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) {
        this.logout(e.message);
        return undefined;
      }
      const key = `${what}: ${(e as Error).message}`;
      if (key !== this.lastLoadError) toast(key, 'error');
      this.lastLoadError = key;
      return undefined;
    }
  }
  private lastLoadError = '';

  async reloadAll(): Promise<void> {
    await Promise.all([this.reloadAnchors(), this.reloadDevices(), this.reloadSettings()]);
    await this.reloadSite();
  }

  async reloadAnchors(): Promise<void> {
    const r = await this.guarded('loading anchors', () => this.api.get<ListResult<'anchors', Anchor>>('/v1/anchors'));
    if (!r) return;
    const next = r.anchors ?? [];
    const sig = (l: Anchor[]) => l.map((a) => `${a.id}@${a.version}`).join(',');
    if (sig(next) === sig(this.store.anchors)) return;
    this.store.anchors = next;
    this.store.anchorsChanged.emit();
  }

  async reloadDevices(): Promise<void> {
    const r = await this.guarded('loading devices', () => this.api.get<ListResult<'devices', Device>>('/v1/devices'));
    if (!r) return;
    this.store.devices = r.devices ?? [];
    this.store.devicesChanged.emit();
  }

  async reloadSettings(): Promise<void> {
    const r = await this.guarded('loading settings', () => this.api.get<SettingsResponse>('/v1/config/settings'));
    if (!r) return;
    const before = JSON.stringify(this.store.settings);
    this.store.settings = r.settings ?? null;
    if (JSON.stringify(this.store.settings) !== before) this.store.settingsChanged.emit();
  }

  /** The site shown: the one most anchors belong to, else the first listed; null when there is none. */
  async reloadSite(): Promise<void> {
    const r = await this.guarded('loading sites', () => this.api.get<ListResult<'sites', Site>>('/v1/sites'));
    if (!r) return;
    const sites = r.sites ?? [];
    const counts = new Map<string, number>();
    for (const a of this.store.anchors) if (a.site_id !== '0') counts.set(a.site_id, (counts.get(a.site_id) ?? 0) + 1);
    const best = [...counts.entries()].sort((a, b) => b[1] - a[1])[0]?.[0];
    this.store.site = sites.find((s) => s.id === best) ?? sites[0] ?? null;
    this.store.siteChanged.emit();
  }

  /** A board for people: "anchor 0x02 (…0002)", "tag …0001", else its hex id. */
  boardLabel(deviceId: string): string {
    const a = this.store.anchorByDevice(deviceId);
    if (a) return `anchor ${a.id} (${deviceShort(deviceId)})`;
    const d = this.store.deviceById(deviceId);
    return d?.role === 'ROLE_TAG' ? `tag ${deviceShort(deviceId)}` : deviceHex(deviceId);
  }

  setSite(site: Site): void {
    this.store.site = site;
    this.store.siteChanged.emit();
  }
}
