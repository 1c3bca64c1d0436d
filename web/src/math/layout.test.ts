import { describe, expect, it } from 'vitest';
import { layoutOf, layoutProblem, obstacleProblem, obstaclesBody, wallProblem, wallsBody } from './layout';

describe('site layout JSON', () => {
  it('fills the proto defaults and keeps given values, an explicit 0 included', () => {
    const l = layoutOf({
      walls: [{ from: { x_m: 1, y_m: 2 }, to: { x_m: 3 } }, { from: {}, to: { y_m: 1 }, height_m: 2.5, attenuation_db: 0 }],
      obstacles: [{ footprint: [{ x_m: 0, y_m: 0 }, { x_m: 1, y_m: 0 }, { x_m: 1, y_m: 1 }], name: 'desk' }],
    });
    expect(l.walls[0]).toEqual({ a: { x: 1, y: 2 }, b: { x: 3, y: 0 }, height: 3, attenuationDb: 6 });
    expect(l.walls[1]).toEqual({ a: { x: 0, y: 0 }, b: { x: 0, y: 1 }, height: 2.5, attenuationDb: 0 });
    expect(l.obstacles[0]).toMatchObject({ zMin: 0, zMax: 3, attenuationDb: 10, name: 'desk' });
    expect(layoutOf(null)).toEqual({ walls: [], obstacles: [] });
  });

  it('round-trips through the PATCH body', () => {
    const site = {
      walls: [{ from: { x_m: 1, y_m: 2 }, to: { x_m: 3, y_m: 4 }, height_m: 2, attenuation_db: 5 }],
      obstacles: [{ footprint: [{ x_m: 0, y_m: 0 }, { x_m: 1, y_m: 0 }, { x_m: 1, y_m: 1 }], z_min_m: 0.5, z_max_m: 1, attenuation_db: 12, name: 'a' }],
    };
    const l = layoutOf(site);
    expect(wallsBody(l.walls)).toEqual(site.walls);
    expect(obstaclesBody(l.obstacles)).toEqual(site.obstacles);
  });

  it('names the problems with the server wording', () => {
    expect(wallProblem({ a: { x: 1, y: 1 }, b: { x: 1, y: 1 }, height: 3, attenuationDb: 6 }, 3)).toBe('site.walls[3]: zero length');
    expect(wallProblem({ a: { x: 0, y: 0 }, b: { x: 1, y: 0 }, height: 0, attenuationDb: 6 }, 0)).toBe('site.walls[0]: height_m must be > 0');
    expect(wallProblem({ a: { x: 0, y: 0 }, b: { x: 1, y: 0 }, height: 3, attenuationDb: -1 }, 0)).toBe('site.walls[0]: attenuation_db must be >= 0');
    expect(wallProblem({ a: { x: 0, y: 0 }, b: { x: 1, y: 0 }, height: 3, attenuationDb: 6 }, 0)).toBeNull();
    const tri = [{ x: 0, y: 0 }, { x: 1, y: 0 }, { x: 1, y: 1 }];
    expect(obstacleProblem({ footprint: tri.slice(0, 2), zMin: 0, zMax: 3, attenuationDb: 10, name: '' }, 0)).toBe('site.obstacles[0]: footprint needs 3..16 vertices, got 2');
    expect(obstacleProblem({ footprint: tri, zMin: 4, zMax: 1, attenuationDb: 10, name: '' }, 1)).toBe('site.obstacles[1]: z_min_m > z_max_m');
    expect(obstacleProblem({ footprint: tri, zMin: 0, zMax: 1, attenuationDb: 10, name: 'x'.repeat(65) }, 0)).toBe('site.obstacles[0].name: at most 64 bytes');
    expect(layoutProblem({ walls: Array.from({ length: 257 }, () => ({ a: { x: 0, y: 0 }, b: { x: 1, y: 0 }, height: 3, attenuationDb: 6 })), obstacles: [] }))
      .toBe('site.walls: 257 walls, at most 256');
    expect(layoutProblem({ walls: [], obstacles: [{ footprint: tri, zMin: 0, zMax: 1, attenuationDb: 10, name: '' }] })).toBeNull();
  });
});
