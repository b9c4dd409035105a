"""The reference stack: exact landmark annotations, spacing, the 20 m landmark switch."""

import numpy as np

from specmon.sim.camera import Camera
from specmon.sim.camera import markings as mk
from specmon.sim.vision.references import StackConfig, build_stack, reference_xs

from vision_fixtures import SMALL, karb, scene, small_stack


def test_reference_landmarks_are_the_projections_of_the_landmarks():
    stack, cam, geom = small_stack(), Camera(), scene().geometry
    for ref in stack.refs[::7]:
        px, depth = cam.project(ref.pose, mk.landmarks(geom, ref.landmark_set))
        assert np.all(depth > 0)
        np.testing.assert_allclose(ref.landmarks_px, px, atol=1e-9)
        assert len(ref.points) >= 15, f"reference at x={ref.pose.x:.0f} m has too few features"


def test_landmark_switch_at_20_m():
    stack = small_stack()
    for ref in stack.refs:
        assert ref.landmark_set == ("corners" if ref.pose.x >= 20.0 else "aiming")
    assert {r.landmark_set for r in stack.refs} == {"corners", "aiming"}


def test_spacing_lets_the_best_index_follow_at_50_m_s_and_20_hz():
    xs = np.array(reference_xs(StackConfig(), mk.aiming_point(karb().length_m)[0]))
    steps = -np.diff(xs)
    assert np.all(steps >= StackConfig().min_step_m - 1e-9)
    # a frame every 2.5 m: the previous best and the two after it always bracket the aircraft
    corners = xs[1:] >= 20
    assert np.all(steps[corners] <= 0.06 * xs[:-1][corners] + 1.5)


def test_stack_is_deterministic():
    cfg = StackConfig(x_max_m=120.0, x_min_m=100.0)
    a = build_stack(karb(), Camera(), scene(), cfg)
    b = build_stack(karb(), Camera(), scene(), cfg)
    assert len(a) == len(b) >= 2
    for ra, rb in zip(a.refs, b.refs):
        assert np.array_equal(ra.points, rb.points) and np.array_equal(ra.descriptors, rb.descriptors)


def test_a_stack_stored_on_disk_loads_bit_for_bit(tmp_path, monkeypatch):
    from specmon.sim.vision import stackstore

    monkeypatch.setenv("SPECMON_CACHE_DIR", str(tmp_path))
    cfg = StackConfig(x_max_m=130.0, x_min_m=10.0)  # both landmark sets
    built = []

    def build():
        built.append(1)
        return build_stack(karb(), Camera(), scene(), cfg)

    a = stackstore.stored_stack(karb(), Camera(), 0, cfg, build)
    path = stackstore.stack_path(karb(), Camera(), 0, cfg)
    assert path.is_file() and path.parent == tmp_path / "vision"
    b = stackstore.stored_stack(karb(), Camera(), 0, cfg, build)
    assert len(built) == 1 and len(a) == len(b) >= 10
    for ra, rb in zip(a.refs, b.refs):
        for name in ("index", "pose", "landmark_set", "roi", "margin_px", "scale", "template_scale", "template_roi"):
            assert getattr(ra, name) == getattr(rb, name), name
        for name in ("landmarks_px", "ground_h", "points", "descriptors", "region_w"):
            x, y = getattr(ra, name), getattr(rb, name)
            assert x.dtype == y.dtype and np.array_equal(x, y), name
        for name in ("image", "zm", "sd", "hinv", "sd_t"):
            assert np.array_equal(getattr(ra.template, name), getattr(rb.template, name)), name
    assert {k: v.tolist() for k, v in a.landmarks_w.items()} == {k: v.tolist() for k, v in b.landmarks_w.items()}
    # with the scene, its textures travel with the stack: a new process need not make them
    from specmon.sim.camera import RunwayScene

    stackstore.save_stack(a, tmp_path / "with-textures.npz", scene())
    fresh = RunwayScene(scene().geometry, scene().seed)
    stackstore.load_stack(tmp_path / "with-textures.npz", cfg, fresh)
    assert "runway_pyramid" in fresh.__dict__ and "terrain_pyramid" in fresh.__dict__
    for name, levels in fresh.textures().items():
        made = RunwayScene(scene().geometry, scene().seed).textures()[name]
        assert len(levels) == len(made) and all(np.array_equal(x, y) for x, y in zip(levels, made))
    # another camera, runway or configuration is another file
    other = stackstore.stack_path(karb(), Camera(), 0, StackConfig(x_max_m=131.0, x_min_m=10.0))
    assert other != path
    # a damaged file is built again, not trusted
    path.write_bytes(path.read_bytes()[:1000])  # truncated
    stackstore.stored_stack(karb(), Camera(), 0, cfg, build)
    assert len(built) == 2


def test_the_stack_folder_keeps_the_stacks_used_last(tmp_path, monkeypatch):
    import fcntl
    import os
    import time

    from specmon.sim.vision import stackstore

    now = 1.0e9
    folder = tmp_path / "vision"
    folder.mkdir()
    for i in range(6):  # stack-0 used last, stack-5 first
        path = folder / f"stack-{i}.npz"
        path.write_bytes(b"x")
        path.with_suffix(".lock").write_bytes(b"")
        os.utime(path, (now - 3600.0 * i, now - 3600.0 * i))
    old = folder / "stack-old.npz"  # used 40 days ago
    old.write_bytes(b"x")
    os.utime(old, (now - 40 * 86400.0, now - 40 * 86400.0))
    half = folder / "abc.tmp"  # a write left half done two hours ago
    half.write_bytes(b"x")
    os.utime(half, (now - 7200.0, now - 7200.0))
    with open(folder / "stack-4.lock", "a") as held:  # another process loading stack-4
        fcntl.flock(held, fcntl.LOCK_EX)
        removed = stackstore.prune(folder, keep=3, now=now)
    left = sorted(p.name for p in folder.iterdir())
    assert sorted(p.name for p in removed) == ["abc.tmp", "stack-3.npz", "stack-5.npz", "stack-old.npz"]
    assert left == ["stack-0.lock", "stack-0.npz", "stack-1.lock", "stack-1.npz", "stack-2.lock", "stack-2.npz",
                    "stack-4.lock", "stack-4.npz"]
    # stored_stack prunes after storing, and a stack loaded counts as used
    for i in (0, 1, 2, 4):
        t = time.time() - 3600.0 * (i + 1)
        os.utime(folder / f"stack-{i}.npz", (t, t))
    monkeypatch.setenv("SPECMON_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(stackstore, "KEEP", 2)
    cfg = StackConfig(x_max_m=60.0, x_min_m=40.0)
    build = lambda: build_stack(karb(), Camera(), scene(), cfg)  # noqa: E731
    stackstore.stored_stack(karb(), Camera(), 0, cfg, build)
    mine = stackstore.stack_path(karb(), Camera(), 0, cfg)
    assert sorted(p.name for p in folder.glob("stack-*.npz")) == sorted(["stack-0.npz", mine.name])
    os.utime(mine, (now, now))  # long unused, then loaded: used now
    stackstore.stored_stack(karb(), Camera(), 0, cfg, build)
    assert mine.stat().st_mtime > now + 1.0
