// Devices (#/devices): every board with role, state, firmware version and OTA state, last seen, acked config revision and
// (tags) the live cross-check state; approve or reject pending boards, identify a board. Rows are
// kept by device id and updated in place so that focus survives the 3 s refresh.
import type { App, View } from '../app';
import type { CommandResponse, Device, DeviceResponse, Role } from '../api/types';
import { crossCheckShort, deviceHex, num } from '../api/json';
import { otaCell } from '../api/firmware';
import { fmtAge, h } from '../ui/dom';
import { toast, toastError } from '../ui/toast';

interface Row {
  tr: HTMLTableRowElement;
  cells: Record<'role' | 'state' | 'fw' | 'ota' | 'hw' | 'seen' | 'addr' | 'acked' | 'cc', HTMLElement>;
  approve: HTMLButtonElement;
  reject: HTMLButtonElement;
  roleSelect: HTMLSelectElement;
  device: Device;
}

const short = (s: string, prefix: string) => s.replace(prefix, '').toLowerCase();

export class DevicesView implements View {
  readonly el: HTMLElement;
  private readonly tbody = h('tbody');
  private readonly rows = new Map<string, Row>();
  private readonly empty = h('p', { class: 'muted', hidden: true }, 'No boards have contacted the gateway yet.');
  private ccTimer: ReturnType<typeof setTimeout> | null = null;
  private visible = false;

  constructor(private readonly app: App) {
    const table = h('table', { testid: 'devices-table', class: 'grid-table' },
      h('caption', {}, 'Boards. Pending boards wait for approval (uwbd --enroll manual).'),
      h('thead', {}, h('tr', {}, ...['Board', 'Role', 'State', 'Firmware', 'OTA', 'Hardware', 'Last seen', 'Short address', 'Acked config', 'Cross-check', 'Actions'].map((t) => h('th', { scope: 'col', class: t === 'Hardware' || t === 'Short address' ? 'wide-only' : undefined }, t)))),
      this.tbody);
    this.el = h('section', { class: 'view view-devices' }, h('div', { class: 'table-wrap' }, table), this.empty);
    app.store.devicesChanged.on(() => this.sync());
    app.store.tagsChanged.on(() => {
      if (this.visible && !this.ccTimer) this.ccTimer = setTimeout(() => { this.ccTimer = null; this.syncCrossCheck(); }, 500);
    });
  }

  private makeRow(d: Device): Row {
    const td = () => h('td');
    const cells = { role: td(), state: td(), fw: td(), ota: h('td', { testid: 'device-ota' }), hw: h('td', { class: 'wide-only' }), seen: td(), addr: h('td', { class: 'wide-only' }), acked: td(), cc: td() };
    const roleSelect = h('select', { testid: 'device-approve-role', 'aria-label': `Role for board ${deviceHex(d.id)}` },
      h('option', { value: 'ROLE_UNSPECIFIED' }, 'as requested'), h('option', { value: 'ROLE_TAG' }, 'tag'), h('option', { value: 'ROLE_ANCHOR' }, 'anchor'));
    const approve = h('button', { type: 'button', testid: 'device-approve', 'aria-label': `Approve board ${deviceHex(d.id)}` }, 'Approve');
    const reject = h('button', { type: 'button', testid: 'device-reject', class: 'danger', 'aria-label': `Reject board ${deviceHex(d.id)}` }, 'Reject');
    const identify = h('button', { type: 'button', testid: 'device-identify', class: 'secondary', 'aria-label': `Identify board ${deviceHex(d.id)}` }, 'Identify');
    approve.addEventListener('click', () => void this.act(d.id, 'approve', { role: roleSelect.value as Role }));
    reject.addEventListener('click', () => void this.act(d.id, 'reject', {}));
    identify.addEventListener('click', () => void this.identify(d.id));
    const tr = h('tr', { testid: 'device-row', 'data-device-id': d.id },
      h('th', { scope: 'row', title: `id ${d.id}` }, deviceHex(d.id)),
      cells.role, cells.state, cells.fw, cells.ota, cells.hw, cells.seen, cells.addr, cells.acked, cells.cc,
      h('td', {}, h('div', { class: 'actions' }, roleSelect, approve, reject, identify)));
    const row: Row = { tr, cells, approve, reject, roleSelect, device: d };
    this.rows.set(d.id, row);
    return row;
  }

  private sync(): void {
    const seen = new Set<string>();
    const latest = Math.max(0, ...this.app.store.devices.map((d) => num(d.acked_revision)));
    for (const d of this.app.store.devices) {
      seen.add(d.id);
      const r = this.rows.get(d.id) ?? this.makeRow(d);
      r.device = d;
      r.tr.dataset.state = d.state;
      r.tr.dataset.role = d.role;
      r.cells.role.textContent = d.role === 'ROLE_UNSPECIFIED' ? '—' : short(d.role, 'ROLE_');
      r.cells.state.textContent = short(d.state, 'DEVICE_STATE_');
      r.cells.state.className = `state-${short(d.state, 'DEVICE_STATE_')}`;
      r.cells.fw.textContent = d.firmware_version || '—';
      r.cells.fw.dataset.version = d.firmware_version ?? '';
      const ota = otaCell(d.ota);
      r.cells.ota.textContent = ota.text;
      r.cells.ota.title = ota.title;
      r.cells.ota.className = ota.state === 'failed' || ota.state === 'rolled_back' ? 'bad' : ota.state === 'downloading' || ota.state === 'verifying' || ota.state === 'ready' || ota.state === 'trial' ? 'wait' : '';
      r.tr.dataset.ota = ota.state;
      r.cells.hw.textContent = d.hardware_revision || '—';
      r.cells.seen.textContent = fmtAge(d.last_seen_ms);
      r.cells.seen.title = Number(d.last_seen_ms) ? new Date(Number(d.last_seen_ms)).toLocaleString() : '';
      r.cells.addr.textContent = d.has_short_address ? `0x${d.short_address.toString(16).padStart(4, '0')}` : '—';
      const acked = num(d.acked_revision);
      r.cells.acked.textContent = d.last_config_refused ? `${acked} (refused ${d.last_result_revision}: ${d.last_config_error})` : acked ? String(acked) : 'none';
      r.cells.acked.className = d.last_config_refused ? 'bad' : acked && acked < latest ? 'wait' : '';
      const pending = d.state === 'DEVICE_STATE_PENDING';
      r.approve.hidden = d.state === 'DEVICE_STATE_APPROVED';
      r.roleSelect.hidden = !pending && d.state !== 'DEVICE_STATE_REJECTED';
      r.reject.hidden = !pending;
      this.tbody.append(r.tr);
    }
    for (const [id, r] of this.rows)
      if (!seen.has(id)) {
        r.tr.remove();
        this.rows.delete(id);
      }
    this.empty.hidden = this.rows.size > 0;
    this.syncCrossCheck();
  }

  private syncCrossCheck(): void {
    for (const r of this.rows.values()) {
      const t = this.app.store.tags.get(r.device.id);
      const cc = t ? crossCheckShort(t.latest.cross_check) : r.device.role === 'ROLE_TAG' ? 'no_data' : '';
      r.cells.cc.textContent = cc === '' ? '—' : cc === 'diverged' ? `diverged (${t!.latest.discrepancy_m.toFixed(2)} m)` : cc.replace('_', ' ');
      r.cells.cc.className = cc ? `cc-${cc}` : '';
      r.tr.dataset.crosscheck = cc || 'none';
    }
  }

  private async act(id: string, verb: 'approve' | 'reject', body: object): Promise<void> {
    try {
      const r = await this.app.api.post<DeviceResponse>(`/v1/devices/${id}:${verb}`, body);
      toast(`Board ${deviceHex(id)} ${verb === 'approve' ? 'approved' : 'rejected'}`);
      if (verb === 'approve') this.app.ack.watch(num(r.config_revision), `Board ${deviceHex(id)} approved`);
    } catch (e) {
      toastError(e);
    }
    await this.app.reloadDevices();
  }

  private async identify(id: string): Promise<void> {
    try {
      const r = await this.app.api.post<CommandResponse>(`/v1/devices/${id}:identify`, { duration_ms: 5000 });
      toast(r.sent ? `Board ${deviceHex(id)} blinks for 5 s` : `Board ${deviceHex(id)}: identify not sent`);
    } catch (e) {
      toastError(e);
    }
  }

  show(): void {
    this.visible = true;
    this.sync();
  }
  hide(): void {
    this.visible = false;
  }
}
