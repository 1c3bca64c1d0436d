// Time of the LOS-aware accuracy grid (math/dop.ts errorGrid over math/los.ts), the work the map's
// heatmap does on the main thread whenever the anchors, the layout or the tag height change.
//   npx vite-node bench/heatmap-bench.ts [repeats]
// Prints one JSON line per case: grid size, anchors, walls, obstacles, ms per grid (min / median of
// `repeats`, default 5), and the cells seeing fewer than 4 anchors in LOS. Machine load matters.
import { errorGrid, gridAround, type Vec3 } from '../src/math/dop';
import { EMPTY_LAYOUT, type Layout, type Obstacle, type Wall } from '../src/math/los';

const repeats = Number(process.argv[2] ?? 5);

function hall(): { anchors: Vec3[]; layout: Layout } {
  // About 100 x 60 m: 40 anchors at 6 m on a grid, 10 x 10 racks 7 x 1.2 m, 5 m high, one outer wall.
  const anchors: Vec3[] = [];
  for (let i = 0; i < 8; i++) for (let j = 0; j < 5; j++) anchors.push({ x: 5 + i * 12.8, y: 5 + j * 12.5, z: 6 });
  const obstacles: Obstacle[] = [];
  for (let r = 0; r < 10; r++)
    for (let c = 0; c < 10; c++) {
      const x = 5 + c * 9, y = 5 + r * 5.5;
      obstacles.push({ footprint: [{ x, y }, { x: x + 7, y }, { x: x + 7, y: y + 1.2 }, { x, y: y + 1.2 }], zMin: 0, zMax: 5, attenuationDb: 10, name: '' });
    }
  const walls: Wall[] = [{ a: { x: 0, y: 0 }, b: { x: 100, y: 0 }, height: 8, attenuationDb: 10 }];
  return { anchors, layout: { walls, obstacles } };
}

function room(): { anchors: Vec3[]; layout: Layout } {
  // The paper room's five anchors and a wall across it with one rack (the e2e scenario's layout).
  const anchors: Vec3[] = [
    { x: 0.81, y: 3.63, z: 3.01 }, { x: 0.81, y: 6.38, z: 3.01 }, { x: 6.31, y: 7.66, z: 2.83 }, { x: 6.72, y: 3.65, z: 2.64 }, { x: 2.77, y: 0.07, z: 0.91 },
  ];
  return {
    anchors,
    layout: {
      walls: [{ a: { x: 3.77, y: -0.1 }, b: { x: 3.77, y: 7.8 }, height: 4, attenuationDb: 6 }],
      obstacles: [{ footprint: [{ x: 1.8, y: 1.6 }, { x: 2.7, y: 1.6 }, { x: 2.7, y: 3.1 }, { x: 1.8, y: 3.1 }], zMin: 0, zMax: 3, attenuationDb: 10, name: '' }],
    },
  };
}

function time(name: string, anchors: Vec3[], layout: Layout): void {
  const spec = gridAround(anchors, 2, 160); // what the heatmap layer uses
  const ms: number[] = [];
  let under = 0;
  for (let i = 0; i < repeats; i++) {
    const t0 = performance.now();
    under = errorGrid(spec, anchors, 1, 0.1, '3d', layout).underFourLos;
    ms.push(performance.now() - t0);
  }
  ms.sort((a, b) => a - b);
  console.log(JSON.stringify({
    case: name, cells: spec.cols * spec.rows, cols: spec.cols, rows: spec.rows, anchors: anchors.length,
    walls: layout.walls.length, obstacles: layout.obstacles.length, ms_min: +ms[0].toFixed(1),
    ms_median: +ms[Math.floor(ms.length / 2)].toFixed(1), under_four_los: under,
  }));
}

const r = room(), h = hall();
time('paper room, no layout', r.anchors, EMPTY_LAYOUT);
time('paper room, 1 wall + 1 rack', r.anchors, r.layout);
time('hall, no layout', h.anchors, EMPTY_LAYOUT);
time('hall, 1 wall + 100 racks', h.anchors, h.layout);
