// Which boards have acked a config revision (GET /v1/config/status). Pure.
import type { ConfigStatus } from './types';
import { deviceHex, num } from './json';

export interface BoardAck {
  deviceId: string;
  acked: boolean;
  ackedRevision: number;
  refused: boolean;
  error: string;
}

export interface AckSummary {
  revision: number;
  boards: BoardAck[];
  allAcked: boolean;
}

/** Boards of `status` against `revision` (0 = the status' latest revision). A board that acked a
 *  later revision has acked this one too; a refusal of this revision (or a later one) counts as not acked. */
export function ackSummary(status: ConfigStatus, revision: number): AckSummary {
  const rev = revision > 0 ? revision : num(status.latest_revision);
  const boards = (status.boards ?? []).map((b) => {
    const refused = b.refused && num(b.refused_revision) >= rev;
    return {
      deviceId: deviceHex(String(b.device_id)),
      ackedRevision: num(b.acked_revision),
      acked: num(b.acked_revision) >= rev && !refused,
      refused,
      error: b.error ?? '',
    };
  });
  return { revision: rev, boards, allAcked: boards.every((b) => b.acked) };
}
