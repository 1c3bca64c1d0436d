import { describe, expect, it } from 'vitest';
import { formatSurveyCsv, parseSurveyCsv, splitCsvLine } from './csv';

describe('survey CSV', () => {
  it('parses the full header, hex and decimal devices, default delay', () => {
    const r = parseSurveyCsv('id,x,y,z,antenna_delay,device\nA1,0.81,3.63,3.01,16385,0x02\nA2,1,2,3,,\n');
    expect(r.problems).toEqual([]);
    expect(r.rows).toEqual([
      { id: 'A1', x_m: 0.81, y_m: 3.63, z_m: 3.01, antenna_delay_ticks: 16385, device_id: '0x0000000000000002' },
      { id: 'A2', x_m: 1, y_m: 2, z_m: 3, antenna_delay_ticks: 0, device_id: '0x0000000000000000' },
    ]);
  });

  it('accepts the short header, CRLF, comments and blank lines', () => {
    const r = parseSurveyCsv('\uFEFFid,x,y,z\r\n# survey of hall B\r\n\r\nB:1,-1.5,2,0.5\r\n');
    expect(r.problems).toEqual([]);
    expect(r.rows[0]).toMatchObject({ id: 'B:1', x_m: -1.5, antenna_delay_ticks: 0, device_id: '0x0000000000000000' });
  });

  it('reports every bad line with its number and what is wrong', () => {
    const r = parseSurveyCsv('id,x,y,z,antenna_delay\nA1,1,2,3,16385\nA 2,1,2,3,0\nA3,one,2,3,0\nA4,1,2,3,70000\nA1,0,0,0,0\nA5,1,2,3,4,5\n');
    expect(r.rows.map((x) => x.id)).toEqual(['A1']);
    expect(r.problems.map((p) => p.line)).toEqual([3, 4, 5, 6, 7]);
    expect(r.problems[0].message).toMatch(/id "A 2"/);
    expect(r.problems[1].message).toMatch(/x "one" is not a number/);
    expect(r.problems[2].message).toMatch(/antenna_delay "70000"/);
    expect(r.problems[3].message).toMatch(/repeats line 2/);
    expect(r.problems[4].message).toMatch(/6 fields/);
  });

  it('rejects a wrong header and an empty file', () => {
    expect(parseSurveyCsv('name,x,y,z\nA,1,2,3').problems[0]).toMatchObject({ line: 1 });
    expect(parseSurveyCsv('id,x,y,z,colour\n').problems[0].message).toMatch(/header/);
    expect(parseSurveyCsv('').problems[0].message).toMatch(/empty/);
  });

  it('round trips through formatSurveyCsv, quoting where needed', () => {
    const rows = [
      { id: 'A1', x_m: 0.81, y_m: -3.63, z_m: 3.01, antenna_delay_ticks: 16390, device_id: '0xffffffffffffffff' },
      { id: 'A2', x_m: 1, y_m: 2, z_m: 3, antenna_delay_ticks: 0, device_id: '0x0000000000000000' },
    ];
    const text = formatSurveyCsv(rows);
    expect(text).toBe('id,x,y,z,antenna_delay,device\nA1,0.81,-3.63,3.01,16390,0xffffffffffffffff\nA2,1,2,3,0,\n');
    expect(parseSurveyCsv(text).rows).toEqual(rows);
    // Decimal input (older files) gives the same id in the one form.
    expect(parseSurveyCsv('id,x,y,z,antenna_delay,device\nA,1,2,3,0,18446744073709551615').rows[0].device_id).toBe('0xffffffffffffffff');
    expect(splitCsvLine('"a,b",c,"d""e"')).toEqual(['a,b', 'c', 'd"e']);
    expect(parseSurveyCsv('id,x,y,z,antenna_delay,device\nA,1,2,3,0,18446744073709551616').problems[0].message).toMatch(/64-bit/);
  });
});
