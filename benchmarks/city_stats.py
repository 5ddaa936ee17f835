"""Statistics of the paper-city generator: buildings per city, ground coverage, and how
often the straight start-goal line is blocked.  Usage: python benchmarks/city_stats.py [N]"""

import sys

import numpy as np

import uavplan

n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
counts, cover, blocked = [], [], 0
for seed in range(n):
    w = uavplan.paper_city(seed)
    b = w.boxes
    counts.append(len(b))
    cover.append(((b[:, 3] - b[:, 0]) * (b[:, 4] - b[:, 1])).sum() / (500 * 500))
    blocked += not w.segment_free(w.start, w.goal)
print(f"{n} cities: buildings per city median {np.median(counts):.0f} (min {min(counts)}, max {max(counts)}), "
      f"ground covered median {100 * np.median(cover):.1f} %, straight start-goal line blocked in "
      f"{blocked}/{n} = {100 * blocked / n:.1f} %")
