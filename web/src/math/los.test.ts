import { describe, expect, it } from 'vitest';
import { readFileSync } from 'node:fs';
import { blockers, crossesObstacle, crossesWall, lineOfSight, lineOfSightPrepared, prepareLayout, visibleAnchors, type Obstacle, type Wall } from './los';
import { layoutOf } from './layout';
import type { Site } from '../api/types';

interface Cases {
  layout: Pick<Site, 'walls' | 'obstacles'>;
  cases: Array<{ why: string; p: [number, number, number]; q: [number, number, number]; blockers: number }>;
}
// Shared with the gateway's test (daemon/store/store_site_layout_test.cpp): both sides must agree.
const shared = JSON.parse(readFileSync(new URL('./los-cases.json', import.meta.url), 'utf8')) as Cases;
const v = ([x, y, z]: [number, number, number]) => ({ x, y, z });

describe('line of sight (the gateway SiteRf test in TS)', () => {
  const layout = layoutOf(shared.layout);
  for (const c of shared.cases) {
    it(`${c.why}: ${c.blockers} blocker(s), both directions`, () => {
      expect(blockers(v(c.p), v(c.q), layout)).toBe(c.blockers);
      expect(blockers(v(c.q), v(c.p), layout)).toBe(c.blockers);
      expect(lineOfSight(v(c.p), v(c.q), layout)).toBe(c.blockers === 0);
    });
  }

  const wall: Wall = { a: { x: 0, y: 0 }, b: { x: 0, y: 4 }, height: 2, attenuationDb: 6 };
  it('a wall counts at its very end and its very top (closed intervals), not beyond', () => {
    expect(crossesWall({ x: -1, y: 4, z: 1 }, { x: 1, y: 4, z: 1 }, wall)).toBe(true);
    expect(crossesWall({ x: -1, y: 4.01, z: 1 }, { x: 1, y: 4.01, z: 1 }, wall)).toBe(false);
    expect(crossesWall({ x: -1, y: 2, z: 2 }, { x: 1, y: 2, z: 2 }, wall)).toBe(true);
    expect(crossesWall({ x: -1, y: 2, z: 2.01 }, { x: 1, y: 2, z: 2.01 }, wall)).toBe(false);
    expect(crossesWall({ x: -1, y: 2, z: -0.5 }, { x: 1, y: 2, z: -0.5 }, wall)).toBe(false);
  });

  const box: Obstacle = { footprint: [{ x: 0, y: 0 }, { x: 2, y: 0 }, { x: 2, y: 2 }, { x: 0, y: 2 }], zMin: 1, zMax: 2, attenuationDb: 10, name: '' };
  it('an obstacle: the part of the link inside its height slab decides', () => {
    expect(crossesObstacle({ x: -1, y: 1, z: 1.5 }, { x: 3, y: 1, z: 1.5 }, box)).toBe(true);
    expect(crossesObstacle({ x: -1, y: 1, z: 0.5 }, { x: 3, y: 1, z: 0.5 }, box)).toBe(false);
    // steep link: in the slab only for x in [1.25, 1.5], which is over the box
    expect(crossesObstacle({ x: 1, y: 1, z: 0 }, { x: 2, y: 1, z: 4 }, box)).toBe(true);
    // the same slope, shifted: in the slab for x in [3.25, 3.5], beside the box
    expect(crossesObstacle({ x: 3, y: 1, z: 0 }, { x: 4, y: 1, z: 4 }, box)).toBe(false);
    // reversed winding is the same prism
    const rev = { ...box, footprint: [...box.footprint].reverse() };
    expect(crossesObstacle({ x: -1, y: 1, z: 1.5 }, { x: 3, y: 1, z: 1.5 }, rev)).toBe(true);
  });

  it('visibleAnchors drops the blocked ones only', () => {
    const anchors = [{ x: -3, y: 2, z: 1 }, { x: 3, y: 2, z: 1 }, { x: 3, y: 6, z: 1 }];
    const seen = visibleAnchors({ x: 2, y: 2, z: 1 }, anchors, { walls: [wall], obstacles: [] });
    expect(seen).toEqual([anchors[1], anchors[2]]);
    expect(visibleAnchors({ x: 2, y: 2, z: 1 }, anchors, { walls: [], obstacles: [] })).toEqual(anchors);
  });
});

describe('prepared layout (bounding boxes first)', () => {
  it('answers exactly as the plain test on a dense grid of links', () => {
    const l = layoutOf(shared.layout);
    const prepared = prepareLayout(l);
    let blocked = 0, n = 0;
    for (let x = -2; x <= 22; x += 1.5)
      for (let y = -2; y <= 16; y += 1.5)
        for (const [qx, qy, qz] of [[5, 5, 2.5], [12, 3, 1], [17.5, 7, 1.5], [3, 13, 2], [20, 12, 0.5]]) {
          const p = { x, y, z: 1 }, q = { x: qx, y: qy, z: qz };
          const plain = lineOfSight(p, q, l);
          expect(lineOfSightPrepared(p, q, prepared)).toBe(plain);
          n++;
          if (!plain) blocked++;
        }
    expect(n).toBeGreaterThan(500);
    expect(blocked).toBeGreaterThan(50); // the cases exercise both answers
    expect(blocked).toBeLessThan(n - 50);
  });
});
