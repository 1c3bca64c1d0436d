#!/usr/bin/env python3
"""Writes hall.toml (issue 12's big site) to stdout, without its anchors.

The layout: a 100 x 60 x 10 m hall, four double rack rows (3 m deep, 5 m high) in two blocks
(x 15-45 and 55-85) with 10 m aisles between them, open docks at both ends (x 0-15, 85-100);
500 tags: 150 forklifts (random walk in an aisle), 200 pickers (loops in an aisle), 150 still
tags (pallets in the dock and aisle staging areas). Deterministic (fixed random seed).

The anchors come from the planner, spliced in by hand after the [[obstacles]]:
  python3 firmware/sim/scenarios/make_hall.py > /tmp/hall.toml
  uwbctl plan /tmp/hall.toml --out-toml /tmp/anchors.toml
"""
import random

ROWS_Y = [8.0, 21.0, 34.0, 47.0]      # south edge of each rack row
DEPTH, HEIGHT = 3.0, 5.0
BLOCKS = [(15.0, 45.0), (55.0, 85.0)]
AISLES = [(0.0, 8.0), (11.0, 21.0), (24.0, 34.0), (37.0, 47.0), (50.0, 60.0)]  # free y strips

rng = random.Random(12)
out = []
w = out.append
w('''# A big site (issue 12): a 100 m x 60 m x 10 m hall with four double rack rows (3 m deep, 5 m high)
# in two blocks (x 15-45 and 55-85), 10 m aisles, open docks at both ends; 40 anchors at 9 m placed
# by the anchor planner (see the [[anchors]] comment); 500 tags, 70 % moving (150 forklifts
# random-walking in an aisle, 200 pickers walking loops) and 30 % still (150 pallets in the docks
# and aisle staging areas). Channel 5 with path loss exponent 1.7 (a high open hall). Written by
# firmware/sim/scenarios/make_hall.py (racks, tags, [plan]) and `uwbctl plan` (anchors).
#
# 40 anchors are more than the host estimator's UWB_MAX_ANCHORS (32, core/estimation/anchor_table.h):
# see docs/simulator.md ("hall.toml") for what that limits.

[site]
name = "hall"
size_m = [100.0, 60.0, 10.0]
''')
for y in ROWS_Y:
    for x0, x1 in BLOCKS:
        w(f'''[[obstacles]]                 # double rack row
min = [{x0:.1f}, {y:.1f}, 0.0]
max = [{x1:.1f}, {y + DEPTH:.1f}, {HEIGHT:.1f}]
attenuation_db = 10.0
fp_extra_db = 10.0
bias_min_m = 0.2
bias_max_m = 0.8
''')
w('@ANCHORS@\n')
tid = 1024
for i in range(150):
    y0, y1 = AISLES[i % len(AISLES)]
    w(f'''[[tags]]                      # forklift
id = {tid}
motion = "random_walk"
box_min = [2.0, {y0 + 1.0:.1f}, 1.8]
box_max = [98.0, {y1 - 1.0:.1f}, 2.2]
speed_mps = 2.5
seed = {5000 + i}
''')
    tid += 1
for i in range(200):
    y0, y1 = AISLES[i % len(AISLES)]
    x = rng.uniform(3.0, 87.0)
    ya = rng.uniform(y0 + 1.0, (y0 + y1) / 2)
    yb = rng.uniform((y0 + y1) / 2, y1 - 1.0)
    w(f'''[[tags]]                      # picker
id = {tid}
motion = "waypoints"
points = [[{x:.2f}, {ya:.2f}], [{x + 10:.2f}, {ya:.2f}], [{x + 10:.2f}, {yb:.2f}], [{x:.2f}, {yb:.2f}]]
height_m = 1.2
speed_mps = 1.2
''')
    tid += 1
for i in range(150):
    if i % 2 == 0:  # docks
        x = rng.uniform(2.0, 13.0) if i % 4 == 0 else rng.uniform(87.0, 98.0)
        y = rng.uniform(2.0, 58.0)
    else:           # aisle staging
        y0, y1 = AISLES[i % len(AISLES)]
        x = rng.uniform(2.0, 98.0)
        y = rng.uniform(y0 + 0.5, y1 - 0.5)
    w(f'''[[tags]]                      # pallet (still)
id = {tid}
motion = "static"
position = [{x:.2f}, {y:.2f}, {rng.choice([0.3, 1.0, 1.5]):.1f}]
''')
    tid += 1
w('''[phy]
channel = 5

[channel]
range_noise_m = 0.04
path_loss_exponent = 1.7
power_bias = true
capture = true
capture_margin_db = 10.0

[sim]
seed = 1212
clock_ppm_spread = 15.0
clock_drift_ppm_per_sqrt_s = 0.02
antenna_delay_spread_ticks = 16.0

[ranging]
method = "one-to-many"
rate_hz = 10.0
''')
cols = []
for y in ROWS_Y:
    for x0, x1 in BLOCKS:
        x = x0
        while x <= x1 + 1e-9:
            cols.append(f'[{x:g}, {y + DEPTH / 2:g}]')
            x += 4.0
w('''# Anchor planning (`uwbctl plan`, docs/operations.md "Planning anchors"): anchors at 9 m (below the
# 10 m roof) on the walls every 3 m, on the rack faces every 6 m and on top of the racks (the middle
# of each rack row every 4 m); the goal: every floor point at 1.5 m in line of sight of 4 anchors
# with fixed-height HDOP <= 2.5.
[plan]
mounting_height_m = 9.0
tag_height_m = 1.5
grid_m = 1.0
min_anchors = 4
max_hdop = 2.5
outline_spacing_m = 3.0
obstacle_faces = true
obstacle_face_spacing_m = 6.0
columns = [
  ''' + ',\n  '.join(', '.join(cols[i:i + 8]) for i in range(0, len(cols), 8)) + ''',
]
''')
print('\n'.join(out), end='')
