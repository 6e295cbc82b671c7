"""ringleader._core: shapes, dtypes, errors, and agreement with the laws it implements."""

import math

import numpy as np
import pytest

from ringleader import _core
from ringleader.scenario.expr import compile_expr


def _world(**kw):
    base = dict(mass=1.0, damping=1.0, kd=9.0, alpha=3.0, kr=0.15, leader_fixed=True, dt=1e-3)
    base.update(kw)
    return _core.World(**base)


def test_snapshot_and_ids_have_documented_shapes_and_dtypes():
    w = _world()
    w.set_leader([0.0, 0.0])
    w.add_robot(1, [3.0, 0.0], charge=10.0, ks=1.0)
    w.add_robot(5, [0.0, 3.0], charge=10.0, ks=1.0)
    ids = w.ids()
    assert ids.dtype == np.int64 and ids.tolist() == [0, 1, 5]
    snap = w.snapshot()
    assert snap.dtype == np.float64 and snap.shape == (3, 5)
    assert snap[1, :2].tolist() == [3.0, 0.0]


def test_run_samples_every_k_steps_and_fills_out_in_place():
    w = _world()
    w.add_robot(1, [3.0, 0.0], charge=10.0, ks=1.0)
    a = w.run(100, 10)
    assert a.shape == (10, 2, 5) and a.dtype == np.float64
    assert w.steps == 100 and math.isclose(w.time, 0.1)
    out = np.zeros((5, 2, 5))
    r = w.run(50, 10, out=out)
    assert r is out or np.shares_memory(r, out)
    assert np.all(out[:, 1, 0] != 0.0)


@pytest.mark.parametrize("bad", [np.zeros((5, 2, 5), np.float32), np.zeros((4, 2, 5)),
                                 np.zeros((5, 2, 5))[:, :, ::-1]])
def test_run_rejects_a_wrong_out_buffer_instead_of_copying(bad):
    w = _world()
    w.add_robot(1, [3.0, 0.0])
    with pytest.raises((TypeError, ValueError)):
        w.run(50, 10, out=bad)


def test_bad_parameters_and_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="out of range"):
        _world(mass=0.0)
    with pytest.raises(ValueError, match="dt"):
        _world(dt=0.0)
    with pytest.raises(ValueError, match="field"):
        _world(field="magnetic")
    w = _world()
    w.add_robot(1, [1.0, 1.0])
    with pytest.raises(ValueError, match="duplicate"):
        w.add_robot(1, [2.0, 2.0])
    with pytest.raises(ValueError, match="not finite"):
        w.add_robot(2, [math.nan, 0.0])
    with pytest.raises(ValueError, match="2 numbers"):
        w.add_robot(3, [1.0, 2.0, 3.0])
    with pytest.raises(KeyError):
        w.remove_robot(42)
    with pytest.raises(ValueError, match="half"):
        w.add_obstacle([0, 0], [0, 1])
    with pytest.raises(ValueError, match="invalid program"):
        _world(leader_force=[[(5, 0.0)], [(0, 1.0)]])  # DIV on an empty stack


def test_leader_force_program_drives_the_leader_by_eq_10():
    # f = (8, 0): terminal velocity f / (B + kd) = 0.8 along x.
    fx = compile_expr("8")
    fy = compile_expr("0*sin(x/4)")
    w = _world(leader_fixed=False, leader_force=[list(fx.code), list(fy.code)], kr=0.0)
    w.set_leader([0.0, 0.0])
    w.add_robot(1, [3.0, 0.0], charge=0.0, ks=1.0)
    w.step(20000)
    lead = w.snapshot()[0]
    assert lead[2] == pytest.approx(0.8, rel=1e-6) and abs(lead[3]) < 1e-12


def test_float_and_double_worlds_agree_on_example_1():
    pts = [(-3, 3), (1, 1), (5, 2), (5, 5)]
    out = []
    for cls in (_core.World, _core.WorldF32):
        w = cls(mass=1, damping=1, kd=9, alpha=3, kr=0.15, leader_fixed=True, dt=1e-3)
        for i, p in enumerate(pts):
            w.add_robot(i + 1, p, charge=10.0, ks=1.0)
        w.step(5000)
        out.append(w.positions())
    assert out[0].shape == out[1].shape == (4, 2)
    assert np.allclose(out[0], out[1], rtol=0, atol=1e-3)


def test_controller_matches_the_stepper_for_one_step():
    """The per-robot controller (what a robot process runs) and the stepper give the same force."""
    w = _world(kr=10.0, leader_fixed=True)
    pts = [(5.0, 5.0), (2.0, 4.0), (4.0, 4.0), (5.0, 1.0)]
    for i, p in enumerate(pts):
        w.add_robot(i + 1, p, charge=10.0, ks=100.0)
    w.set_leader([4.0, 5.0])
    w.step(1)  # forces computed from the initial state
    forces = w.forces()
    for k, p in enumerate(pts):
        c = _core.Controller(alpha=3.0, kr=10.0, ks=100.0, charge=10.0)
        nb = np.array([[q[0], q[1], 10.0] for j, q in enumerate(pts) if j != k])
        f, status = c.update(p, [0.0, 0.0], 0.0, [4.0, 5.0], nb)
        assert f.shape == (2,) and f.dtype == np.float64
        assert np.allclose(f, forces[k], rtol=1e-12, atol=1e-9)


def test_controller_survives_garbage_neighbours_without_nan():
    c = _core.Controller(alpha=3.0, kr=10.0, ks=100.0, charge=10.0)
    nb = np.array([[math.nan, 1.0, 10.0], [math.inf, 0.0, 10.0], [1.0, 1.0, math.nan],
                   [4.0, 0.0, 10.0]])
    f, status = c.update([3.0, 0.0], [0.0, 0.0], 0.0, [0.0, 0.0], nb)
    assert f.shape == (2,) and np.all(np.isfinite(f))
    assert status & _core.STATUS_FLAGS["nonfinite_input"]
    with pytest.raises(ValueError):
        c.update([3.0, 0.0], [0.0, 0.0], 0.0, [0.0, 0.0], np.zeros((2, 2)))


def test_ellipse_of_rectangle_is_lemma_2():
    a2, b2 = _core.ellipse_of_rectangle([25.0, 25.0], [4.0, 3.0])
    assert a2 == pytest.approx(1 / 32) and b2 == pytest.approx(1 / 18)


@pytest.mark.parametrize("max_force", [0.0, 20.0])
def test_world_releases_nothing_nan_with_robots_at_one_point(max_force):
    w = _world(kr=10.0, max_force=max_force)
    w.add_robot(1, [1.0, 1.0], charge=10.0, ks=100.0)
    w.add_robot(2, [1.0, 1.0 + 1e-12], charge=10.0, ks=100.0)
    w.add_robot(3, [0.0, 0.0], charge=10.0, ks=100.0)  # exactly at the fixed centre
    w.step(2000)
    snap = w.snapshot()
    assert snap.shape == (4, 5) and np.all(np.isfinite(snap))  # the leader and three robots
    p = snap[1:, :2]
    d = [np.hypot(*(p[i] - p[j])) for i in range(3) for j in range(i)]
    assert min(d) > 0.5  # separated, deterministically
    if max_force:
        # saturated: the robots settle on the circle (radius >= alpha) as a triangle
        assert np.allclose(np.hypot(p[:, 0], p[:, 1]), 3.0, rtol=0.05)


def test_format_csv_writes_what_python_percent_g_writes():
    rng = np.random.default_rng(11)
    ints = rng.integers(0, 10 ** 12, 2000).astype(np.float64)  # ties: 11-12 digit integers
    bits = rng.integers(0, 2 ** 63, 5000, dtype=np.int64).view(np.float64)  # any exponent
    x = np.concatenate([[np.nan, -np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, 1e16, 2.0 / 3.0,
                         9999999999.5, 99999999995.0, 10000000005.0, 9.9999999995e-5, 1e-300],
                        rng.standard_normal(500) * 10.0 ** rng.integers(-20, 20, 500),
                        rng.uniform(-100.0, 100.0, 2000), ints, ints + 0.5, ints * 5.0 + 5.0,
                        bits[np.isfinite(bits)], -bits[np.isfinite(bits)]])
    k = np.arange(x.size, dtype=np.int64) - 7
    flags = (k % 3 == 0)
    want = "".join(f"{'%.10g' % a},{b},{int(c)}\n" for a, b, c in zip(x.tolist(), k.tolist(),
                                                                   flags.tolist()))
    assert _core.format_csv([x, k, flags]).decode("ascii") == want


def _messages(*args, **kw):
    text, offsets = _core.format_messages(*args, **kw)
    assert offsets[0] == 0 and offsets[-1] == len(text)
    return [text[a:b].decode() for a, b in zip(offsets[:-1].tolist(), offsets[1:].tolist())]


def _ten(v: float) -> float:
    """v rounded to ten significant digits (trajectory.csv's); the largest ten-digit double
    where those digits are no double (they read back as infinity)."""
    r = float("%.10g" % v)
    return math.copysign(1.797693134e308, v) if math.isinf(r) else r


def _ten_digits(v: float) -> str:
    """What json.dumps writes for v rounded to ten significant digits."""
    return repr(_ten(v))


def test_format_messages_writes_floats_to_ten_digits_as_repr_and_json_reads_them_back():
    rng = np.random.default_rng(12)
    bits = rng.integers(0, 2 ** 63, 20000, dtype=np.int64).view(np.float64)  # any exponent
    ints = rng.integers(0, 10 ** 12, 3000).astype(np.float64)  # ties: 11-12 digit integers
    x = np.concatenate([bits[np.isfinite(bits)], -bits[np.isfinite(bits)],
                        rng.standard_normal(5000) * 10.0 ** rng.integers(-8, 20, 5000),
                        rng.uniform(-100.0, 100.0, 5000), ints, ints + 0.5, ints * 5.0 + 5.0,
                        [0.0, -0.0, 5e-324, 1e-4, 9.999e-5, 1e-5, 1e15, 1e16, 9999999999999998.0,
                         1.7976931348623157e308, 0.1 + 0.2, 100.0, 2.0 ** 53, 1e22, 123.456,
                         9999999999.5, 99999999995.0, 10000000005.0, 0.00048828125, 2.0 ** -20,
                         1e-300, 2.5e-308, 9.9999999995e-5, 999999999950000.0]])
    got = _messages("{$0}", group_columns=[x])
    assert got == [_ten_digits(v) for v in x.tolist()]
    assert [float(g) for g in got] == [_ten(v) for v in x.tolist()]
    assert [_core.json_number(v) for v in x[:50].tolist()] == got[:50]


def test_format_messages_writes_null_for_what_json_cannot_hold():
    assert _messages('{"e":{$0}}', group_columns=[np.array([np.nan, np.inf, -np.inf, 1.5])]) == [
        '{"e":null}', '{"e":null}', '{"e":null}', '{"e":1.5}']


def test_format_messages_joins_each_groups_rows_between_head_and_tail():
    got = _messages('{"t":{$0},"n":{$1},"p":[', '{"id":{@0},"x":{@1},"s":"{@2}","t":{$0}}', "]}",
                    group_columns=[np.array([0.5, 1.0, 2.0]), np.array([2, 0, 1])],
                    row_columns=[np.array([3, 4, 5]), np.array([1.0, -2.5, 1e-7]),
                                 (np.array([1, 0, 1]), ["active", "frozen"])],
                    row_starts=np.array([0, 2, 2, 3]))
    assert got == ['{"t":0.5,"n":2,"p":[{"id":3,"x":1.0,"s":"frozen","t":0.5},'
                   '{"id":4,"x":-2.5,"s":"active","t":0.5}]}',
                   '{"t":1.0,"n":0,"p":[]}',
                   '{"t":2.0,"n":1,"p":[{"id":5,"x":1e-07,"s":"frozen","t":2.0}]}']
    import json
    assert [len(json.loads(m)["p"]) for m in got] == [2, 0, 1]
    assert _messages("{$0}", group_columns=[np.zeros(0)]) == []


def test_format_messages_refuses_what_it_cannot_format_naming_it():
    with pytest.raises(ValueError, match="head template names group column 1 but 1 were given"):
        _core.format_messages("{$1}", group_columns=[np.zeros(2)])
    with pytest.raises(ValueError, match="only the row template may"):
        _core.format_messages("{@0}", group_columns=[np.zeros(2)], row_columns=[np.zeros(2)])
    with pytest.raises(ValueError, match="is not {\\$k} or {@k}"):
        _core.format_messages("{$x}", group_columns=[np.zeros(2)])
    with pytest.raises(ValueError, match="group column 1 has 3 values for 2 groups"):
        _core.format_messages("{$0}{$1}", group_columns=[np.zeros(2), np.zeros(3)])
    with pytest.raises(ValueError, match="index 2 is not one of its 2 strings"):
        _core.format_messages("{$0}", group_columns=[(np.array([0, 2]), ["a", "b"])])
    with pytest.raises(ValueError, match="row_starts must rise"):
        _core.format_messages("[", "{@0}", "]", row_columns=[np.zeros(2)],
                              row_starts=np.array([0, 2, 1]))
    with pytest.raises(ValueError, match="row_starts must rise"):
        _core.format_messages("[", "{@0}", "]", row_columns=[np.zeros(2)],
                              row_starts=np.array([0, 3]))
    with pytest.raises(TypeError, match="neither float, integer"):
        _core.format_messages("{$0}", group_columns=[np.array(["a"])])
    with pytest.raises(ValueError, match="how many messages"):
        _core.format_messages("x")


def test_format_csv_refuses_columns_of_unequal_length_or_kind():
    with pytest.raises(ValueError, match="column 1 has 2 rows, column 0 has 3"):
        _core.format_csv([np.zeros(3), np.zeros(2)])
    with pytest.raises(ValueError, match="column 0 is not 1-D"):
        _core.format_csv([np.zeros((3, 2))])
    with pytest.raises(TypeError, match="neither float nor integer"):
        _core.format_csv([np.array(["a", "b"])])
    assert _core.format_csv([]) == b""
