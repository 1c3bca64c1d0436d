import { describe, expect, it } from 'vitest';
import { ackSummary } from './ack';

const board = (id: string, acked: string, refused = false, refusedRev = '0') => ({
  device_id: id, acked_revision: acked, up_to_date: false, refused, refused_revision: refusedRev, error: refused ? 'bad' : '',
});

describe('ackSummary', () => {
  it('a board has acked the revision when its acked revision is at least it', () => {
    const s = ackSummary({ latest_revision: '5', boards: [board('2', '5'), board('3', '4'), board('4', '6')] }, 5);
    expect(s.boards.map((b) => b.acked)).toEqual([true, false, true]);
    expect(s.allAcked).toBe(false);
    expect(ackSummary({ latest_revision: '5', boards: [board('2', '5')] }, 5).allAcked).toBe(true);
  });

  it('revision 0 means the latest; a refusal of it is not an ack', () => {
    const s = ackSummary({ latest_revision: '7', boards: [board('2', '7'), board('3', '6', true, '7')] }, 0);
    expect(s.revision).toBe(7);
    expect(s.boards[1]).toMatchObject({ acked: false, refused: true, error: 'bad' });
  });

  it('no boards: nothing to wait for', () => {
    expect(ackSummary({ latest_revision: '1', boards: [] }, 1).allAcked).toBe(true);
  });
});

import { anchorStatus, ONLINE_MS } from './anchor-status';
import type { Anchor, Device } from './types';

describe('anchorStatus', () => {
  const anchor = (device: string) => ({ id: 'A', device_id: device }) as Anchor;
  const dev = (state: Device['state'], seen: number) => ({ id: '2', state, last_seen_ms: String(seen) }) as Device;
  const lookup = (d?: Device) => ({ deviceById: (id: string) => (d && d.id === id ? d : undefined) });
  it('no board, not enrolled, pending, online within ONLINE_MS, else stale', () => {
    const now = 1_000_000;
    expect(anchorStatus(lookup(), anchor('0'), now)).toBe('no_board');
    expect(anchorStatus(lookup(), anchor('2'), now)).toBe('no_board');
    expect(anchorStatus(lookup(dev('DEVICE_STATE_PENDING', now)), anchor('2'), now)).toBe('pending');
    expect(anchorStatus(lookup(dev('DEVICE_STATE_APPROVED', now - ONLINE_MS + 1)), anchor('2'), now)).toBe('online');
    expect(anchorStatus(lookup(dev('DEVICE_STATE_APPROVED', now - ONLINE_MS)), anchor('2'), now)).toBe('stale');
  });
});
