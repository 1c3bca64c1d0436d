// Floor-plan placement and two-point calibration. Pure maths, no DOM.
//
// sites.proto: site = R(rotation_rad) * ((u, v) - origin_px) / scale_px_per_m. An image's pixel rows
// grow downwards while the site's y grows upwards, so the dashboard reads (u, v) as (column, -row):
// origin_px is the ordinary pixel (column, row) of the site origin, and with rotation 0 the image
// appears upright (not mirrored) with its right towards +x and its top towards +y.

export interface Placement {
  scale_px_per_m: number;
  origin_x_px: number;
  origin_y_px: number;
  rotation_rad: number;
}

export interface XY {
  x: number;
  y: number;
}

/** Image pixel (column, row) to site metres. */
export function pixelToSite(p: Placement, col: number, row: number): XY {
  const du = col - p.origin_x_px;
  const dv = -(row - p.origin_y_px);
  const c = Math.cos(p.rotation_rad), s = Math.sin(p.rotation_rad);
  return { x: (c * du - s * dv) / p.scale_px_per_m, y: (s * du + c * dv) / p.scale_px_per_m };
}

/** Site metres to image pixel (column, row); the inverse of pixelToSite. */
export function siteToPixel(p: Placement, x: number, y: number): { col: number; row: number } {
  const c = Math.cos(p.rotation_rad), s = Math.sin(p.rotation_rad);
  const du = (c * x + s * y) * p.scale_px_per_m;
  const dv = (-s * x + c * y) * p.scale_px_per_m;
  return { col: p.origin_x_px + du, row: p.origin_y_px - dv };
}

/** The SVG transform matrix(a b c d e f) that draws the image (pixel units) into an SVG whose user
 *  units are site metres with y flipped (svg_y = -site_y), as the map's SVG overlay uses. */
export function svgMatrix(p: Placement): [number, number, number, number, number, number] {
  // svg = M * (col, row, 1): x = site.x, y = -site.y
  const o = pixelToSite(p, 0, 0);
  const ex = pixelToSite(p, 1, 0);
  const ey = pixelToSite(p, 0, 1);
  return [ex.x - o.x, -(ex.y - o.y), ey.x - o.x, -(ey.y - o.y), o.x, -o.y];
}

/** Site-frame bounding box of a width x height image. */
export function imageBounds(p: Placement, width: number, height: number): { min: XY; max: XY } {
  const corners = [pixelToSite(p, 0, 0), pixelToSite(p, width, 0), pixelToSite(p, 0, height), pixelToSite(p, width, height)];
  return {
    min: { x: Math.min(...corners.map((q) => q.x)), y: Math.min(...corners.map((q) => q.y)) },
    max: { x: Math.max(...corners.map((q) => q.x)), y: Math.max(...corners.map((q) => q.y)) },
  };
}

export interface Calibration {
  /** The two picked image pixels (column, row). */
  p1: { col: number; row: number };
  p2: { col: number; row: number };
  /** Known distance between them, metres (> 0). */
  distance_m: number;
  /** Site coordinates of the first point, metres. */
  site1: XY;
  /** Direction from the first to the second point in the site frame, radians from +x towards +y. */
  bearing_rad: number;
}

/** Placement that puts p1 at site1 and p2 at distance_m along bearing_rad from it. Throws an Error
 *  saying what is wrong for coincident points or a non-positive distance. */
export function calibrate(c: Calibration): Placement {
  if (!(c.distance_m > 0) || !Number.isFinite(c.distance_m)) throw new Error('calibration: the distance must be a positive number of metres');
  const du = c.p2.col - c.p1.col;
  const dv = -(c.p2.row - c.p1.row);
  const px = Math.hypot(du, dv);
  if (!(px >= 1)) throw new Error('calibration: the two points must be at least one pixel apart');
  const scale = px / c.distance_m;
  const rotation = normaliseAngle(c.bearing_rad - Math.atan2(dv, du));
  // origin: site1 = R (p1 - o) / scale  =>  (u1, v1) - o = scale * R' site1
  const cr = Math.cos(rotation), sr = Math.sin(rotation);
  const bu = scale * (cr * c.site1.x + sr * c.site1.y);
  const bv = scale * (-sr * c.site1.x + cr * c.site1.y);
  // (u, v) = (col, -row): o_u = col1 - bu; o_v = -row1 - bv, and origin_y_px is a row: -o_v
  return { scale_px_per_m: scale, origin_x_px: c.p1.col - bu, origin_y_px: c.p1.row + bv, rotation_rad: rotation };
}

/** Angle in (-pi, pi]. */
export function normaliseAngle(a: number): number {
  let r = a % (2 * Math.PI);
  if (r <= -Math.PI) r += 2 * Math.PI;
  if (r > Math.PI) r -= 2 * Math.PI;
  return r;
}

/** A first placement for a new image: fit it over the box [min, max] (site metres), upright. */
export function fitPlacement(width: number, height: number, min: XY, max: XY): Placement {
  const w = Math.max(max.x - min.x, 1e-3), h = Math.max(max.y - min.y, 1e-3);
  const scale = Math.min(width / w, height / h);
  // top-left pixel (0, 0) at (min.x, max.y)
  return { scale_px_per_m: scale, origin_x_px: -min.x * scale, origin_y_px: max.y * scale, rotation_rad: 0 };
}
