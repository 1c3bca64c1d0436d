import { describe, expect, it } from 'vitest';
import { calibrate, fitPlacement, imageBounds, pixelToSite, siteToPixel, svgMatrix, type Placement } from './floorplan';

describe('placement', () => {
  const p: Placement = { scale_px_per_m: 50, origin_x_px: 100, origin_y_px: 400, rotation_rad: 0 };

  it('origin pixel is the site origin; right is +x, up is +y', () => {
    expect(pixelToSite(p, 100, 400)).toEqual({ x: 0, y: 0 });
    const q = pixelToSite(p, 150, 300);
    expect(q.x).toBeCloseTo(1, 12);
    expect(q.y).toBeCloseTo(2, 12);
  });

  it('rotation turns image axes into site axes', () => {
    const r = { ...p, rotation_rad: Math.PI / 2 };
    const q = pixelToSite(r, 150, 400); // 1 m to the image's right -> +y
    expect(q.x).toBeCloseTo(0, 12);
    expect(q.y).toBeCloseTo(1, 12);
  });

  it('siteToPixel inverts pixelToSite', () => {
    const r = { scale_px_per_m: 37.5, origin_x_px: -12, origin_y_px: 80, rotation_rad: 0.7 };
    for (const [c, w] of [[0, 0], [640, 480], [13.5, -7]]) {
      const s = pixelToSite(r, c, w);
      const b = siteToPixel(r, s.x, s.y);
      expect(b.col).toBeCloseTo(c, 9);
      expect(b.row).toBeCloseTo(w, 9);
    }
  });

  it('svgMatrix maps pixels to (site x, -site y)', () => {
    const r = { scale_px_per_m: 20, origin_x_px: 5, origin_y_px: 9, rotation_rad: -0.4 };
    const [a, b, c, d, e, f] = svgMatrix(r);
    for (const [col, row] of [[0, 0], [100, 30], [7, 250]]) {
      const s = pixelToSite(r, col, row);
      expect(a * col + c * row + e).toBeCloseTo(s.x, 9);
      expect(b * col + d * row + f).toBeCloseTo(-s.y, 9);
    }
  });

  it('imageBounds and fitPlacement', () => {
    const fit = fitPlacement(1000, 800, { x: -1, y: -1 }, { x: 11, y: 9 });
    expect(fit.scale_px_per_m).toBeCloseTo(80, 12);
    const b = imageBounds(fit, 1000, 800);
    expect(b.min.x).toBeCloseTo(-1, 9);
    expect(b.max.y).toBeCloseTo(9, 9);
    expect(b.min.y).toBeCloseTo(-1, 9);
    expect(b.max.x).toBeCloseTo(11.5, 9);
  });
});

describe('calibrate', () => {
  it('two points along the image x axis, 5 m apart, first at the origin', () => {
    const c = calibrate({ p1: { col: 100, row: 500 }, p2: { col: 350, row: 500 }, distance_m: 5, site1: { x: 0, y: 0 }, bearing_rad: 0 });
    expect(c.scale_px_per_m).toBeCloseTo(50, 12);
    expect(c.rotation_rad).toBeCloseTo(0, 12);
    expect(c.origin_x_px).toBeCloseTo(100, 9);
    expect(c.origin_y_px).toBeCloseTo(500, 9);
  });

  it('round trip: the picked points land where they were declared, any rotation', () => {
    const cal = { p1: { col: 812, row: 97 }, p2: { col: 233, row: 611 }, distance_m: 7.25, site1: { x: 2.5, y: -1.25 }, bearing_rad: 2.2 };
    const p = calibrate(cal);
    const s1 = pixelToSite(p, cal.p1.col, cal.p1.row);
    const s2 = pixelToSite(p, cal.p2.col, cal.p2.row);
    expect(s1.x).toBeCloseTo(2.5, 9);
    expect(s1.y).toBeCloseTo(-1.25, 9);
    expect(Math.hypot(s2.x - s1.x, s2.y - s1.y)).toBeCloseTo(7.25, 9);
    expect(Math.atan2(s2.y - s1.y, s2.x - s1.x)).toBeCloseTo(2.2, 9);
    expect(p.scale_px_per_m).toBeCloseTo(Math.hypot(812 - 233, 97 - 611) / 7.25, 9);
  });

  it('says what is wrong with bad input', () => {
    const base = { p1: { col: 0, row: 0 }, p2: { col: 10, row: 0 }, distance_m: 1, site1: { x: 0, y: 0 }, bearing_rad: 0 };
    expect(() => calibrate({ ...base, distance_m: 0 })).toThrow(/distance/);
    expect(() => calibrate({ ...base, distance_m: NaN })).toThrow(/distance/);
    expect(() => calibrate({ ...base, p2: { col: 0.2, row: 0 } })).toThrow(/apart/);
  });
});
