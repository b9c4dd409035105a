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
