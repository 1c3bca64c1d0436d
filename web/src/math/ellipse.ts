// Confidence ellipse of a 2-D position from its 2x2 covariance (m^2). Pure maths, no DOM.
//
// "3-sigma" here is the 2-D chi-square region with the probability of the 1-D 3-sigma interval
// (99.73 %): the ellipse { d : d' C^-1 d <= k^2 } with k^2 = chi2inv(0.9973, 2 dof) = -2 ln(0.0027)
// = 11.83, k = 3.44. (Scaling each axis by plain 3 would contain only 1 - e^-4.5 = 98.9 % in 2-D.)

/** k for the 99.73 % (3-sigma equivalent) region of a 2-D Gaussian: sqrt(-2 ln(1 - 0.9973)). */
export const K_3SIGMA_2D = Math.sqrt(-2 * Math.log(1 - 0.9973));

export interface Ellipse {
  /** Semi-major and semi-minor axis, metres (already scaled by k). */
  a: number;
  b: number;
  /** Angle of the major axis from +x towards +y, radians in (-pi/2, pi/2]. */
  angle: number;
}

/** Eigen-decomposition of the symmetric [[xx, xy], [xy, yy]]; null when not positive semi-definite
 *  or not finite. Tiny negative eigenvalues from rounding are clamped to 0. */
export function covarianceEllipse(xx: number, xy: number, yy: number, k = K_3SIGMA_2D): Ellipse | null {
  if (![xx, xy, yy, k].every(Number.isFinite)) return null;
  const mean = (xx + yy) / 2;
  const half = (xx - yy) / 2;
  const r = Math.hypot(half, xy);
  const l1 = mean + r;
  let l2 = mean - r;
  const eps = 1e-12 * Math.max(1, Math.abs(l1));
  if (l1 < -eps || l2 < -eps) return null;
  if (l2 < 0) l2 = 0;
  const angle = r === 0 ? 0 : 0.5 * Math.atan2(2 * xy, xx - yy);
  return { a: k * Math.sqrt(Math.max(l1, 0)), b: k * Math.sqrt(l2), angle };
}

/** `n` points of the ellipse outline around (cx, cy), for a polygon. */
export function ellipsePoints(cx: number, cy: number, e: Ellipse, n = 36): Array<[number, number]> {
  const out: Array<[number, number]> = [];
  const c = Math.cos(e.angle), s = Math.sin(e.angle);
  for (let i = 0; i < n; i++) {
    const t = (2 * Math.PI * i) / n;
    const u = e.a * Math.cos(t), v = e.b * Math.sin(t);
    out.push([cx + c * u - s * v, cy + s * u + c * v]);
  }
  return out;
}
