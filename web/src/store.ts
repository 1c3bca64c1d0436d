// The page's state: what it loaded from the REST API and what the live stream brought. Views read it
// and subscribe to topics; only src/app.ts and the views' actions write it. Main thread only.
import type { Anchor, Device, PositionUpdate, Site, SiteSettings } from './api/types';
import type { ConnState } from './stream/ws';
import { StreamStats } from './stream/batch';
import { DiagBuffer } from './stream/diag';
import { deviceHex, estimateXY } from './api/json';

export class Topic<T = void> {
  private readonly fns = new Set<(v: T) => void>();
  on(fn: (v: T) => void): () => void {
    this.fns.add(fn);
    return () => this.fns.delete(fn);
  }
  emit(v: T): void {
    for (const fn of [...this.fns]) fn(v);
  }
}

/** The map and the other live views render at most once per animation frame and at most every
 *  this many ms (25 Hz): updates arrive at 10 Hz per tag, so a render per frame would only redraw
 *  the canvas more often for the same information. */
export const RENDER_MIN_INTERVAL_MS = 40;

/** Trail length per tag (points of the server estimate). */
export const TRAIL_POINTS = 60;

export interface TagState {
  id: string;
  latest: PositionUpdate;
  /** Newest last, site metres. */
  trail: Array<[number, number]>;
  diag: DiagBuffer;
}

export class Store {
  token: string | null = null;
  site: Site | null = null;
  anchors: Anchor[] = [];
  devices: Device[] = [];
  settings: SiteSettings | null = null;
  conn: ConnState = 'closed';
  connDetail = '';
  readonly tags = new Map<string, TagState>();
  readonly stats = new StreamStats();

  readonly anchorsChanged = new Topic();
  readonly devicesChanged = new Topic();
  readonly siteChanged = new Topic();
  readonly settingsChanged = new Topic();
  readonly connChanged = new Topic();
  /** After a rendered frame's batch: the ids of the tags that changed. */
  readonly tagsChanged = new Topic<Set<string>>();

  /** Accounting and diagnostics: called for every update as it arrives. */
  ingest(u: PositionUpdate): void {
    this.stats.add(u);
    let t = this.tags.get(u.tag_id);
    if (!t) {
      t = { id: u.tag_id, latest: u, trail: [], diag: new DiagBuffer() };
      this.tags.set(u.tag_id, t);
    }
    t.latest = u;
    t.diag.add(u);
    const p = estimateXY(u.server);
    if (p) {
      t.trail.push([p.x, p.y]);
      if (t.trail.length > TRAIL_POINTS) t.trail.shift();
    }
  }

  anchorByDevice(deviceId: string): Anchor | undefined {
    return this.anchors.find((a) => a.device_id === deviceId && deviceId !== '0');
  }

  deviceById(id: string): Device | undefined {
    const want = deviceHex(id);
    return this.devices.find((d) => deviceHex(d.id) === want);
  }

  /** The filter's range sigma (m), mode and fixed height from the config, with documented defaults
   *  (core/estimation/filter_settings.h: 0.10 m, "3d"). */
  filter(): { sigma: number; mode: '3d' | 'fixed_height'; fixedHeight: number | undefined; sigmaFromConfig: boolean } {
    const f = this.settings?.filter ?? null;
    const sigma = typeof f?.range_sigma_m === 'number' && f.range_sigma_m > 0 ? f.range_sigma_m : undefined;
    return {
      sigma: sigma ?? 0.1,
      sigmaFromConfig: sigma !== undefined,
      mode: f?.mode === 'fixed_height' ? 'fixed_height' : '3d',
      fixedHeight: typeof f?.fixed_height_m === 'number' ? f.fixed_height_m : undefined,
    };
  }
}
