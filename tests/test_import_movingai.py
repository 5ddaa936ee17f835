"""Moving AI .3dmap -> world file: voxels merged into boxes, answering every query as the
voxel world does."""

import numpy as np
import pytest

import uavplan
from cli_util import assert_one_line_error, run_cli
from uavplan.world.importers import import_world
from uavplan.world.importers.movingai import voxels_to_boxes


def test_box_merge_covers_exactly_the_blocked_voxels():
    rng = np.random.default_rng(4)
    for _ in range(200):
        occ = rng.random(tuple(rng.integers(1, 10, 3))) < rng.uniform(0.1, 0.9)
        b = voxels_to_boxes(occ).astype(int)
        count = np.zeros(occ.shape, int)
        for x0, y0, z0, x1, y1, z1 in b:
            count[x0:x1, y0:y1, z0:z1] += 1
        assert np.array_equal(count, occ.astype(int))  # covered once each, nothing else
    full = np.ones((5, 6, 7), bool)
    assert len(voxels_to_boxes(full)) == 1
    assert len(voxels_to_boxes(np.zeros((3, 3, 3), bool))) == 0


@pytest.mark.parametrize("name", ["Simple", "Complex"])
def test_converted_world_answers_like_the_voxel_world(shared_data, tmp_path, name):
    src = shared_data / "movingai3d" / f"{name}.3dmap"
    vw = uavplan.load_world(src)
    out = tmp_path / f"{name}.json"
    proc = run_cli("import", "movingai", src, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "blocked voxels merged into" in proc.stdout
    bw = uavplan.load_world(out)
    assert bw.voxels is None and len(bw.boxes) > 0
    assert np.array_equal(bw.lo, vw.lo) and np.array_equal(bw.hi, vw.hi)
    vol = np.prod(bw.boxes[:, 3:] - bw.boxes[:, :3], axis=1).sum()
    assert vol == np.count_nonzero(vw.voxels.occ)
    rng = np.random.default_rng(0)
    P = rng.uniform(vw.lo, vw.hi, (3000, 3))
    Q = np.clip(P + rng.normal(0, 6, (3000, 3)), vw.lo, vw.hi)
    P[:300] = np.round(P[:300])  # on voxel corners and faces too
    Q[:300] = np.round(Q[:300])
    assert np.array_equal(bw.segments_free(P, Q), vw.segments_free(P, Q))
    assert np.array_equal(bw.points_free(P), vw.points_free(P))


def test_malformed_3dmap(tmp_path):
    bad = tmp_path / "bad.3dmap"
    bad.write_text("voxel 4 4 4\n1 2\n")
    out = tmp_path / "w.json"
    assert_one_line_error(run_cli("import", "movingai", bad, "--out", out), str(bad), "line 2")
    wrong = tmp_path / "map.txt"
    wrong.write_text("voxel 4 4 4\n")
    assert_one_line_error(run_cli("import", "movingai", wrong, "--out", out), ".3dmap")
    assert not out.exists()
    w, rep = import_world("movingai", _tiny(tmp_path))
    assert rep.read == 2 and len(w.boxes) == 1


def _tiny(tmp_path):
    f = tmp_path / "tiny.3dmap"
    f.write_text("voxel 3 3 3\n1 1 1\n1 1 2\n")
    return f
