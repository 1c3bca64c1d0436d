// After a survey edit: which boards acked the new config revision. Polls GET /v1/config/status every
// second until every approved board acked it (or 2 minutes pass). One panel for the whole page.
import type { ApiClient } from '../api/client';
import type { ConfigStatus } from '../api/types';
import { ackSummary } from '../api/ack';
import { deviceHex } from '../api/json';
import { clear, h } from './dom';

const POLL_MS = 1000;
const GIVE_UP_MS = 120000;

export class AckPanel {
  readonly el = h('section', { class: 'ack-panel', hidden: true, 'aria-label': 'Config acknowledgements' });
  private timer: ReturnType<typeof setTimeout> | null = null;
  private generation = 0;

  /** `label` names a board for people (e.g. the anchor installed on it). */
  constructor(
    private readonly api: ApiClient,
    private readonly label: (deviceId: string) => string = deviceHex,
  ) {}

  /** Starts watching `revision` (0 = whatever the status calls latest) after a change described by `what`. */
  watch(revision: number, what: string): void {
    this.stop();
    const gen = ++this.generation;
    const started = Date.now();
    this.el.hidden = false;
    const poll = async () => {
      if (gen !== this.generation) return;
      let status: ConfigStatus;
      try {
        status = await this.api.get<ConfigStatus>('/v1/config/status');
      } catch (e) {
        this.render(null, what, `status unavailable: ${(e as Error).message}`);
        this.timer = setTimeout(() => void poll(), POLL_MS * 3);
        return;
      }
      if (gen !== this.generation) return;
      const s = ackSummary(status, revision);
      const timedOut = Date.now() - started > GIVE_UP_MS;
      this.render(s, what, s.allAcked ? 'all boards acked' : timedOut ? 'stopped waiting after 2 min' : 'waiting for boards…');
      if (!s.allAcked && !timedOut) this.timer = setTimeout(() => void poll(), POLL_MS);
    };
    void poll();
  }

  stop(): void {
    this.generation++;
    if (this.timer) clearTimeout(this.timer);
    this.timer = null;
  }

  private render(s: ReturnType<typeof ackSummary> | null, what: string, note: string): void {
    clear(this.el);
    const close = h('button', { type: 'button', class: 'link', 'aria-label': 'Close acknowledgements' }, 'Close');
    close.addEventListener('click', () => {
      this.stop();
      this.el.hidden = true;
    });
    const head = h('div', { class: 'ack-head' }, h('strong', {}, what), ' ', h('span', { class: 'muted' }, note), ' ', close);
    this.el.append(head);
    if (!s) return;
    const box = h('div', {
      testid: 'ack-status',
      'data-revision': s.revision,
      'data-all-acked': String(s.allAcked),
      class: 'ack-status',
    }, h('span', {}, `Config revision ${s.revision}: `));
    if (s.boards.length === 0) box.append(h('span', { class: 'muted' }, 'no approved boards'));
    for (const b of s.boards) {
      const label = `${this.label(b.deviceId)} ${b.acked ? 'acked' : b.refused ? `refused: ${b.error}` : `at ${b.ackedRevision}`}`;
      box.append(h('span', {
        testid: 'ack-board',
        'data-device-id': b.deviceId,
        'data-acked': String(b.acked),
        class: `ack-board ${b.acked ? 'ok' : b.refused ? 'bad' : 'wait'}`,
        title: b.error || undefined,
      }, label));
    }
    this.el.append(box);
  }
}
