"""Post-processing of drrt_plus's routes on every world family, two source trees on the
same inputs, in one run: time per call and whether the curves are the same bit for bit.

    PYTHONPATH=src python benchmarks/bench_postprocess_families.py --other /work/main/src
        [--families paper,dense,...] [--worlds 4] [--rounds 3] [--out results/x.md]

The inputs are captured once, with this tree: every ``postprocess`` call that
``uavplan.plan(world, method="drrt_plus", seed=world seed)`` makes on worlds 0..N-1 of each
family (the raw path, its alternatives and the settings).  Each round runs one worker
subprocess per tree, in alternating order; a worker warms the kernels up and builds the
worlds outside the timing, then times each call (CPU time of its thread, fastest of
``--repeats``) and hashes its curve.  Reported per family: the median time per call of
each tree (fastest over rounds) and the per-call ratio this / other, median and IQR; and
the number of calls whose curves differ.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from uavplan._io import atomic_write_text

import numpy as np

HERE = Path(__file__).resolve().parent

WORKER = r'''
import hashlib, json, pickle, sys, time
import numpy as np
from uavplan.postprocess import pipeline, warmup
from uavplan.world.families import family_world
calls = pickle.load(open(sys.argv[1], "rb"))
repeats = int(sys.argv[2])
warmup()
worlds = {}
out = []
for fam, seed, path, max_turn, kw in calls:
    w = worlds.get((fam, seed))
    if w is None:
        w = worlds[(fam, seed)] = family_world(fam, seed)
        w.model
    r = pipeline.postprocess(w, path, max_turn, **kw)  # outside the timing
    best = float("inf")
    for _ in range(repeats):
        t0 = time.thread_time()
        pipeline.postprocess(w, path, max_turn, **kw)
        best = min(best, time.thread_time() - t0)
    h = hashlib.sha1(np.ascontiguousarray(r.curve).tobytes()).hexdigest()
    out.append([fam, seed, best, h, r.info.length_out_m, r.info.max_turn_deg, r.info.turn_limit_met])
print(json.dumps(out))
'''


def capture(families, worlds: int) -> list:
    """The post-processing calls of drrt_plus on the families' worlds (this tree)."""
    import uavplan
    from uavplan import api
    from uavplan.world.families import REAL_CITIES, family_world

    calls = []
    orig = api.postprocess
    here = [None]

    def record(world, path, max_turn, **kw):
        kw2 = dict(kw)
        kw2["alternatives"] = [np.array(a, float) for a in kw.get("alternatives", ())]
        calls.append((*here[0], np.array(path, float), max_turn, kw2))
        return orig(world, path, max_turn, **kw)

    api.postprocess = record
    try:
        for fam in families:
            real = fam == "movingai" or fam.split("-")[0] in REAL_CITIES
            for seed in range(min(worlds, 5) if real else worlds):
                here[0] = (fam, seed)
                uavplan.plan(family_world(fam, seed), method="drrt_plus", seed=seed)
    finally:
        api.postprocess = orig
    return calls


def run_worker(src: str, calls_file: str, repeats: int) -> list:
    env = dict(os.environ, PYTHONPATH=src)
    p = subprocess.run([sys.executable, "-c", WORKER, calls_file, str(repeats)], env=env, capture_output=True,
                       text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--other", required=True, help="the other tree's src directory (the anchor)")
    ap.add_argument("--families", default="all")
    ap.add_argument("--worlds", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    from uavplan.world.families import family_names

    fams = family_names() if a.families == "all" else a.families.split(",")
    calls = capture(fams, a.worlds)
    mine = str(HERE.parent / "src")
    load0 = os.getloadavg()
    runs = {"this": [], "other": []}
    with tempfile.TemporaryDirectory() as tmp:
        f = os.path.join(tmp, "calls.pkl")
        with open(f, "wb") as fh:
            pickle.dump(calls, fh)
        for r in range(a.rounds):
            order = (("this", mine), ("other", a.other)) if r % 2 == 0 else (("other", a.other), ("this", mine))
            for who, src in order:
                runs[who].append(run_worker(src, f, a.repeats))
            print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
    load1 = os.getloadavg()
    this = [min(x[i][2] for x in runs["this"]) for i in range(len(calls))]
    other = [min(x[i][2] for x in runs["other"]) for i in range(len(calls))]
    t0, o0 = runs["this"][0], runs["other"][0]
    lines = [f"Post-processing of drrt_plus's routes, this tree / `{a.other}`, on the same {len(calls)} captured "
             f"calls ({a.worlds} worlds per family, 5 at most for real cities and Moving AI); CPU time per call, "
             f"fastest of {a.repeats} repeats and {a.rounds} rounds (worker processes alternating); load average "
             f"{load0[0]:.1f} at the start, {load1[0]:.1f} at the end; "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.", "",
             "| family | calls | other ms, median | this ms, median | this / other per call, median [IQR] "
             "| curves identical | turn limit met (this) |", "|---|---|---|---|---|---|---|"]
    allr, ndiff = [], 0
    for fam in fams:
        idx = [i for i, c in enumerate(calls) if c[0] == fam]
        if not idx:
            continue
        r = [this[i] / other[i] for i in idx]
        allr += r
        same = sum(t0[i][3] == o0[i][3] for i in idx)
        ndiff += len(idx) - same
        q = np.percentile(r, [25, 50, 75])
        lines.append(f"| {fam} | {len(idx)} | {1e3 * np.median([other[i] for i in idx]):.3f} | "
                     f"{1e3 * np.median([this[i] for i in idx]):.3f} | {q[1]:.3f} [{q[0]:.3f}, {q[2]:.3f}] | "
                     f"{same}/{len(idx)} | {sum(bool(t0[i][6]) for i in idx)}/{len(idx)} |")
    q = np.percentile(allr, [25, 50, 75])
    lines.append(f"| all | {len(allr)} | | | {q[1]:.3f} [{q[0]:.3f}, {q[2]:.3f}] | {len(allr) - ndiff}/{len(allr)} | |")
    text = "\n".join(lines) + "\n"
    if a.out:
        atomic_write_text(Path(a.out), text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
