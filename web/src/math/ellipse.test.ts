import { describe, expect, it } from 'vitest';
import { covarianceEllipse, ellipsePoints, K_3SIGMA_2D } from './ellipse';

describe('covarianceEllipse', () => {
  it('uses the 99.73 % chi-square scale in 2-D', () => {
    expect(K_3SIGMA_2D).toBeCloseTo(3.4393, 4);
    // probability inside k-sigma for 2 dof: 1 - exp(-k^2/2)
    expect(1 - Math.exp(-(K_3SIGMA_2D ** 2) / 2)).toBeCloseTo(0.9973, 6);
  });

  it('diagonal covariance: axes along x and y', () => {
    const e = covarianceEllipse(0.04, 0, 0.01, 3)!;
    expect(e.a).toBeCloseTo(0.6, 12);
    expect(e.b).toBeCloseTo(0.3, 12);
    expect(e.angle).toBeCloseTo(0, 12);
    const f = covarianceEllipse(0.01, 0, 0.04, 1)!;
    expect(f.a).toBeCloseTo(0.2, 12);
    expect(Math.abs(f.angle)).toBeCloseTo(Math.PI / 2, 12);
  });

  it('correlated covariance: hand-computed eigenvalues and 45 degree axis', () => {
    // [[2,1],[1,2]] has eigenvalues 3 (along (1,1)) and 1 (along (1,-1))
    const e = covarianceEllipse(2, 1, 2, 1)!;
    expect(e.a).toBeCloseTo(Math.sqrt(3), 12);
    expect(e.b).toBeCloseTo(1, 12);
    expect(e.angle).toBeCloseTo(Math.PI / 4, 12);
    const g = covarianceEllipse(2, -1, 2, 1)!;
    expect(g.angle).toBeCloseTo(-Math.PI / 4, 12);
  });

  it('isotropic: a circle', () => {
    const e = covarianceEllipse(0.25, 0, 0.25, 2)!;
    expect(e.a).toBeCloseTo(1, 12);
    expect(e.b).toBeCloseTo(1, 12);
  });

  it('rejects indefinite or non-finite input and clamps rounding noise', () => {
    expect(covarianceEllipse(1, 2, 1)).toBeNull(); // eigenvalues 3 and -1
    expect(covarianceEllipse(NaN, 0, 1)).toBeNull();
    expect(covarianceEllipse(-1, 0, -1)).toBeNull();
    const e = covarianceEllipse(1, 1, 1 - 1e-15, 1)!; // rank one
    expect(e.b).toBeGreaterThanOrEqual(0);
    expect(e.a).toBeCloseTo(Math.sqrt(2), 6);
  });

  it('outline points satisfy the quadratic form d\' C^-1 d = k^2', () => {
    const xx = 0.09, xy = 0.03, yy = 0.04, k = K_3SIGMA_2D;
    const e = covarianceEllipse(xx, xy, yy, k)!;
    const det = xx * yy - xy * xy;
    for (const [x, y] of ellipsePoints(5, -2, e, 24)) {
      const dx = x - 5, dy = y + 2;
      const q = (yy * dx * dx - 2 * xy * dx * dy + xx * dy * dy) / det;
      expect(q).toBeCloseTo(k * k, 9);
    }
  });
});
