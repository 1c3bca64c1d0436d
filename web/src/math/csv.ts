// Survey CSV: header id,x,y,z[,antenna_delay][,device] (ImportAnchorsRequest in anchors.proto).
// Parsing here checks a file before it is sent so that the operator sees every bad line at once;
// the server checks again and writes nothing if one row is bad. Pure, no DOM.
import type { SurveyRow } from '../api/types';
import { deviceHex, isNoBoard } from '../api/json';

export interface CsvProblem {
  line: number; // 1-based
  message: string;
}

export interface ParsedSurvey {
  rows: SurveyRow[];
  problems: CsvProblem[];
}

const ID_RE = /^[A-Za-z0-9_.:-]{1,32}$/;
const REQUIRED = ['id', 'x', 'y', 'z'];
const OPTIONAL = ['antenna_delay', 'device'];

/** Splits one CSV line on commas; double quotes may wrap a field ("" is a quote). */
export function splitCsvLine(line: string): string[] {
  const out: string[] = [];
  let cur = '';
  let quoted = false;
  for (let i = 0; i < line.length; i++) {
    const ch = line[i];
    if (quoted) {
      if (ch === '"' && line[i + 1] === '"') { cur += '"'; i++; }
      else if (ch === '"') quoted = false;
      else cur += ch;
    } else if (ch === '"') quoted = true;
    else if (ch === ',') { out.push(cur.trim()); cur = ''; }
    else cur += ch;
  }
  out.push(cur.trim());
  return out;
}

// A board id in the API's form ("0x" + 16 hex digits) from hex or decimal; none = 0.
function parseDevice(s: string): string | null {
  if (s === '') return deviceHex('0');
  const hex = deviceHex(s);
  return hex.startsWith('0x') ? hex : null;
}

export function parseSurveyCsv(text: string): ParsedSurvey {
  const rows: SurveyRow[] = [];
  const problems: CsvProblem[] = [];
  const lines = text.replace(/^\uFEFF/, '').split(/\r?\n/);
  let header: string[] | null = null;
  const seen = new Map<string, number>();
  lines.forEach((raw, i) => {
    const line = i + 1;
    if (raw.trim() === '' || raw.trim().startsWith('#')) return;
    const f = splitCsvLine(raw);
    if (!header) {
      header = f.map((h) => h.toLowerCase());
      const missing = REQUIRED.filter((r, k) => header![k] !== r);
      const extra = header.slice(4).filter((h) => !OPTIONAL.includes(h));
      if (missing.length || extra.length || header.length > 6)
        problems.push({ line, message: `header must be id,x,y,z[,antenna_delay][,device], got "${raw.trim()}"` });
      return;
    }
    const col = (name: string): string | undefined => {
      const k = header!.indexOf(name);
      return k >= 0 ? f[k] ?? '' : undefined;
    };
    if (f.length > header.length) { problems.push({ line, message: `${f.length} fields, the header has ${header.length}` }); return; }
    const id = col('id') ?? '';
    if (!ID_RE.test(id)) { problems.push({ line, message: `id "${id}" must be 1..32 characters from A-Z a-z 0-9 _ . : -` }); return; }
    if (seen.has(id)) { problems.push({ line, message: `id "${id}" repeats line ${seen.get(id)}` }); return; }
    seen.set(id, line);
    const coords: number[] = [];
    for (const name of ['x', 'y', 'z']) {
      const s = col(name) ?? '';
      const v = s === '' ? NaN : Number(s);
      if (!Number.isFinite(v)) { problems.push({ line, message: `${name} "${s}" is not a number (metres)` }); return; }
      coords.push(v);
    }
    const delayText = col('antenna_delay') ?? '';
    const delay = delayText === '' ? 0 : Number(delayText);
    if (!Number.isInteger(delay) || delay < 0 || delay > 65535) {
      problems.push({ line, message: `antenna_delay "${delayText}" must be an integer 0..65535 (ticks; 0 = default)` });
      return;
    }
    const deviceText = col('device') ?? '';
    const device = parseDevice(deviceText);
    if (device === null) { problems.push({ line, message: `device "${deviceText}" must be a 64-bit board id (decimal or 0x hex)` }); return; }
    rows.push({ id, x_m: coords[0], y_m: coords[1], z_m: coords[2], antenna_delay_ticks: delay, device_id: device });
  });
  if (!header) problems.push({ line: 1, message: 'empty file: expected the header id,x,y,z[,antenna_delay][,device]' });
  return { rows, problems };
}

function field(s: string): string {
  return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

/** The rows as CSV with the full header (the form GET /v1/anchors:export gives). */
export function formatSurveyCsv(rows: readonly SurveyRow[]): string {
  const out = ['id,x,y,z,antenna_delay,device'];
  for (const r of rows) {
    out.push([field(r.id), String(r.x_m), String(r.y_m), String(r.z_m), String(r.antenna_delay_ticks), isNoBoard(r.device_id) ? '' : deviceHex(String(r.device_id))].join(','));
  }
  return out.join('\n') + '\n';
}
