"""Simulations built and stepped from Python: the same run as `sable run`, callbacks, checkpoints."""

import json
import math
import os
import re
import signal
import threading
import time

import numpy as np
import pytest

import sable
from conftest import column, run_cli


def test_a_settling_run_from_a_dict_ends_in_the_state_of_sable_run(sable_bin, tmp_path):
    d = column(t_end=0.05)
    sim = sable.Simulation.from_dict(d, threads=2, series_every=1000)
    steps = sim.run()
    assert steps == 20000 and sim.steps == 20000
    # The same scenario, written as TOML, run by the command on one thread, checkpointed at its last step.
    d["output"] = {"checkpoint_every": 20000}
    path = tmp_path / "column.toml"
    path.write_text(sable.Simulation.dict_to_toml(d))
    out = tmp_path / "out"
    summary = json.loads(run_cli(sable_bin, "run", path, "--out", out, "--json", "--threads", "1", "--quiet").stdout)
    # Bit for bit: the whole dynamic state (positions, velocities, spins, histories, ids).
    assert (out / "checkpoint.bin").read_bytes() == sim.checkpoint()
    mine = sim.summary()
    for key in ("time", "mean_z", "kinetic_energy", "rotational_energy", "elastic_energy", "dissipated_energy",
                "contacts_per_particle", "wall_contacts", "max_overlap_ratio"):
        assert mine[key] == summary[key], key
    assert mine["contacts_per_particle"] > 1.0, "the beads touch by the end"
    # The time series has series.csv's columns, a row every 1000 steps from step 0.
    series = sim.series()
    assert list(series)[:3] == ["time_s", "kinetic_translational_J", "kinetic_rotational_J"]
    # Its times are the run's to 12 digits (the engine's time, added up step by step, is 0.05000000000001481).
    assert len(series["time_s"]) == 21 and series["time_s"][-1] == 0.05 and abs(sim.time - 0.05) < 1e-12
    assert series["potential_J"][-1] < series["potential_J"][0]


def one_sphere_on_a_floor():
    """A 1 mm sphere dropped from touching a floor named "floor" (as the engine's moving-wall test)."""
    return {
        "simulation": {"dt": 2e-7, "t_end": 0.04},
        "fields": {"gravity": [0.0, 0.0, -9.81]},
        "contact": {"law": "hertz-mindlin"},
        "material": [{"name": "m", "young": 1e8, "poisson": 0.3, "density": 2500.0, "restitution": 0.5,
                      "friction": 0.5}],
        "wall": [{"name": "floor", "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "material": "m"}],
        "particles": [{"kind": "list", "positions": [[0.0, 0.0, 1e-3]], "radius": 1e-3, "material": "m"}],
    }


def test_a_callback_that_moves_a_wall_carries_the_sphere_at_its_velocity():
    v = 0.01
    calls = []

    def lift(s):
        calls.append(s.steps)
        if s.steps == 20000:
            s.set_wall_velocity("floor", [0.0, 0.0, v])

    still = sable.Simulation.from_dict(one_sphere_on_a_floor(), threads=1)
    moved = sable.Simulation.from_dict(one_sphere_on_a_floor(), threads=1)
    assert moved.run(steps=190000, callback=lift, every=20000) == 190000
    still.run(steps=190000)
    assert calls == list(range(20000, 190001, 20000))
    assert moved.wall_velocity("floor") == [0.0, 0.0, v] and still.wall_velocity(0) == [0.0, 0.0, 0.0]
    # The sphere rides the floor at its velocity, as high above it as it rested before (the floor rose by
    # v (t - t0)); left alone, it rests.
    rise = v * (moved.time - 20000 * 2e-7)
    assert abs(moved.velocities[0, 2] - v) < 1e-3 * v
    assert abs(moved.positions[0, 2] - still.positions[0, 2] - rise) < 1e-7
    assert abs(still.velocities[0, 2]) < 1e-6 * v
    with pytest.raises(KeyError, match="roof"):
        moved.set_wall_velocity("roof", [0.0, 0.0, 0.0])


def test_a_callback_can_stop_the_run_change_gravity_and_add_and_remove_particles():
    sim = sable.Simulation.from_dict(column(count=100, t_end=0.01), threads=1)
    seen = []

    def steer(s):
        seen.append((s.steps, len(s)))
        if s.steps == 400:
            ids = s.add_particles([[0.006, 0.006, 0.03], [0.003, 0.003, 0.03]], radii=6e-4, material="glass")
            assert list(ids) == [100, 101]
        if s.steps == 800:
            assert s.remove_particles([0, 101]) == 2
            s.gravity = [0.0, 0.0, 0.0]
        if s.steps == 1200:
            s.stop()

    assert sim.run(callback=steer, every=400) == 1200
    assert seen == [(400, 100), (800, 102), (1200, 100)]
    assert sim.gravity == [0.0, 0.0, 0.0] and 0 not in sim.ids and 100 in sim.ids
    # Without gravity, after the removal, nothing accelerates the lone new bead high above the others.
    k = list(sim.ids).index(100)
    v = sim.velocities[k].copy()
    sim.step(100)
    assert np.array_equal(sim.velocities[list(sim.ids).index(100)], v)


def test_checkpoints_restore_the_same_run_bit_for_bit(sable_bin, tmp_path):
    straight = sable.Simulation.from_dict(column(t_end=0.01), threads=1)
    straight.run()
    halves = sable.Simulation.from_dict(column(t_end=0.01), threads=2)
    halves.run(until=0.005)
    data = halves.checkpoint()
    again = sable.Simulation.from_dict(column(t_end=0.01), threads=1)
    again.restore(data)
    assert again.steps == halves.steps == 2000
    again.run()
    assert again.checkpoint() == straight.checkpoint()
    # A checkpoint file written from Python is one `sable run --resume` continues.
    d = column(t_end=0.01)
    d["output"] = {"checkpoint_every": 4000}
    (tmp_path / "column.toml").write_text(sable.Simulation.dict_to_toml(d))
    out = tmp_path / "out"
    out.mkdir()
    halves.save_checkpoint(out / "checkpoint.bin")
    run_cli(sable_bin, "run", tmp_path / "column.toml", "--out", out, "--resume", out, "--quiet")
    assert (out / "checkpoint.bin").read_bytes() == straight.checkpoint()
    # A checkpoint of another run is refused, and the simulation is left as it was.
    other = sable.Simulation.from_dict(column(count=50, t_end=0.01), threads=1)
    with pytest.raises(sable.ScenarioError, match="cannot restore"):
        other.restore(data)
    assert other.steps == 0 and len(other) == 50


def test_bad_input_raises_with_the_key_named():
    d = column()
    d["material"][0]["young"] = -1.0
    with pytest.raises(sable.ScenarioError, match="young"):
        sable.Simulation.from_dict(d)
    d = column()
    d["simulation"]["dtt"] = 1e-5
    with pytest.raises(sable.ScenarioError, match="dtt"):
        sable.Simulation.from_dict(d)
    d = column()
    d["particles"][0]["count"] = "many"
    with pytest.raises(sable.ScenarioError, match="count"):
        sable.Simulation.from_dict(d)
    d = column()
    d["box"]["material"] = object()
    with pytest.raises(TypeError, match="box.material"):
        sable.Simulation.from_dict(d)
    with pytest.raises(sable.ScenarioError, match="cannot read scenario"):
        sable.Simulation.from_file("no/such/file.toml")
    sim = sable.Simulation.from_dict(column(count=20))
    with pytest.raises(ValueError, match="not both"):
        sim.run(until=0.01, steps=10)
    with pytest.raises(sable.ScenarioError, match="gravity"):
        sim.gravity = [math.nan, 0.0, 0.0]
    with pytest.raises(sable.ScenarioError):
        sim.remove_particles([12345])
    assert len(sim) == 20


def test_numpy_views_are_refused_across_a_step_that_reorders_the_particles():
    # Beads inserted at random lie scattered in memory: the first list build puts them in spatial order.
    sim = sable.Simulation.from_dict(column(count=1000, t_end=0.01, top=0.049), threads=1)
    ids0 = sim.ids
    assert np.array_equal(ids0, np.arange(1000))
    view = sim.view()
    ids_view, pos_view = view.ids, view.positions
    assert np.array_equal(ids_view, ids0) and np.array_equal(pos_view, sim.positions)
    assert not pos_view.flags.writeable and not pos_view.flags.owndata
    with pytest.raises(ValueError):
        pos_view[0, 0] = 1.0
    with pytest.raises(ValueError):
        pos_view.setflags(write=True)
    # A step while the views are alive is refused, and nothing changes.
    with pytest.raises(BufferError, match="state view"):
        sim.step(1)
    assert sim.steps == 0 and np.array_equal(ids_view, ids0)
    del view, ids_view
    with pytest.raises(BufferError):
        sim.step(1)  # pos_view still holds the view
    del pos_view
    before = dict(zip(sim.ids, sim.positions))
    sim.step(1)
    ids1 = sim.ids
    assert not np.array_equal(ids1, ids0), "the particles were put in another order"
    assert np.array_equal(np.sort(ids1), ids0)
    # Copies taken before stay what they were; each id moved by at most a step's drift.
    assert np.array_equal(ids0, np.arange(1000))
    moved = max(np.linalg.norm(p - before[i]) for i, p in zip(ids1, sim.positions))
    assert moved < 1e-6
    # A callback's views go when it returns; one kept past it stops the run before the next step.
    kept = []
    sim.run(steps=20, callback=lambda s: s.view().positions.sum(), every=5)
    assert sim.steps == 21
    with pytest.raises(BufferError):
        sim.run(steps=20, callback=lambda s: kept.append(s.view()), every=5)
    assert sim.steps == 25  # the callback at step 25 (every 5 from step 0) kept its view
    kept.clear()
    sim.step(1)
    assert sim.steps == 26


def test_ctrl_c_stops_a_run_between_steps_with_the_gil_released():
    sim = sable.Simulation.from_dict(column(count=300, t_end=10.0), threads=1)
    ticks = []

    busy = []

    def beside():
        # Python runs beside the steps (the GIL is released), then sends Ctrl-C to the process. Reaching
        # into the simulation while it steps is refused with an error, not a crash.
        start = time.monotonic()
        while time.monotonic() - start < 0.4:
            ticks.append(time.monotonic())
            try:
                sim.view()
            except RuntimeError as e:
                busy.append(str(e))
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    t = threading.Thread(target=beside)
    t.start()
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    t.join()
    assert len(ticks) > 10, "the other thread ran while the simulation stepped"
    assert busy and "another thread" in busy[0]
    assert 0 < sim.steps < 4_000_000
    assert np.isfinite(sim.positions).all()
    n = sim.steps
    sim.step(10)
    assert sim.steps == n + 10


def test_a_run_in_many_calls_is_the_run_in_one_call_bit_for_bit():
    one = sable.Simulation.from_dict(column(t_end=0.05, top=0.006), threads=1)
    one.step(16000)  # the beads land on the floor: contacts form
    many = sable.Simulation.from_dict(column(t_end=0.05, top=0.006), threads=2)
    for _ in range(4000):
        many.step(4)
    assert one.summary()["contacts_per_particle"] > 0.5
    assert many.checkpoint() == one.checkpoint()


def test_fields_set_from_a_callback_act_from_the_next_step():
    d = {
        "simulation": {"dt": 1e-3, "t_end": 1.0},
        "particles": [{"kind": "list", "positions": [[0.0, 0.0, 0.0]], "velocities": [[1.0, 0.0, 0.0]],
                       "radius": 0.01, "masses": [2e-3], "charges": [1e-3]}],
    }
    sim = sable.Simulation.from_dict(d)
    assert sim.electric_field == [0.0, 0.0, 0.0]

    def switch(s):
        if s.steps == 100:
            s.electric_field = [0.0, 2.0, 0.0]

    sim.run(steps=300, callback=switch, every=100)
    # q E / m = 1 m/s² along y for the last 200 steps (exact for the leapfrog).
    assert np.allclose(sim.velocities[0], [1.0, 0.2, 0.0], rtol=0, atol=1e-12)
    sim.electric_field = [0.0, 0.0, 0.0]
    sim.magnetic_field = [0.0, 0.0, 2.0]
    speed = np.linalg.norm(sim.velocities[0])
    sim.step(1571)  # a quarter of the cyclotron period 2π m / (q B) = 2π s
    v = sim.velocities[0]
    assert abs(np.linalg.norm(v) - speed) < 1e-12 * speed
    assert np.allclose(v, [0.2, -1.0, 0.0], atol=2e-3)
    with pytest.raises(sable.ScenarioError, match="magnetic"):
        sim.magnetic_field = [0.0, math.inf, 0.0]


def test_a_snapshot_written_from_python_holds_every_particle(tmp_path):
    sim = sable.Simulation.from_dict(column(count=50), threads=1)
    sim.step(10)
    path = tmp_path / "state.vtp"
    sim.write_vtp(path)
    text = path.read_text()
    assert 'NumberOfPoints="50"' in text
    for name in ("radius", "velocity", "force", "id", "material"):
        assert f'Name="{name}"' in text, name


def test_a_region_measured_from_python_is_the_scenario_s_measure():
    # A simple cubic lattice, spacing 2 r: a box whose faces pass through the centres holds π/6 of
    # spheres (each cell between eight centres holds eight eighths), cut exactly at the faces.
    r = 5e-4
    d = {
        "simulation": {"dt": 1e-6, "t_end": 1e-4},
        "contact": {"law": "hertz-mindlin"},
        "material": [{"name": "g", "young": 1e7, "poisson": 0.25, "density": 2500.0, "restitution": 0.5,
                      "friction": 0.4}],
        "particles": [{"kind": "lattice", "material": "g", "origin": [r, r, r], "spacing": 2 * r,
                       "count": [5, 5, 5], "radius": r}],
        "measure": [{"name": "core", "min": [r, r, r], "max": [7 * r, 7 * r, 7 * r], "every": 10}],
    }
    sim = sable.Simulation.from_dict(d, threads=1)
    sim.step(10)
    m = sim.measure([r, r, r], [7 * r, 7 * r, 7 * r])
    assert abs(m["packing_fraction"] - math.pi / 6) < 1e-12
    assert m["particles"] == 64
    row = {k: v[-1] for k, v in sim.measurements()["core"].items()}
    assert all(row[k] == m[k] for k in m), "the same numbers as the scenario's [[measure]]"
    with pytest.raises(ValueError, match="min below max"):
        sim.measure([0.0, 0.0, 0.0], [0.0, 1.0, 1.0])


def test_the_contacts_of_a_settled_bed_carry_its_weight_to_the_floor():
    sim = sable.Simulation.from_dict(column(count=300, t_end=0.12, top=0.008), threads=1)
    sim.run()
    c = sim.contacts()
    k = len(c["id"])
    assert all(len(c[key]) == k for key in c) and k > 300
    pairs = c["wall"] < 0
    # Each particle contact once, with the particle the pair names; 2 pairs / n is the contacts per particle.
    assert np.all(c["other_id"][pairs] >= 0) and np.all(c["other_id"][~pairs] == -1)
    assert 2 * pairs.sum() / len(sim) == sim.summary()["contacts_per_particle"]
    assert np.allclose(np.linalg.norm(c["normal"], axis=1), 1.0)
    assert np.all(c["overlap"] > 0)
    # At rest the floor carries the bed's weight: its contacts push the beads up by m g in all (the side
    # walls' friction carries little of so shallow a bed).
    floor = c["wall"] == sim.wall_names.index("zmin")
    weight = sim.masses.sum() * 9.81
    up = c["force"][floor][:, 2].sum()
    assert sim.summary()["kinetic_energy"] < 1e-3 * weight * 1e-3, "settled: under 0.1% of lifting it by 1 mm"
    assert abs(up - weight) < 0.02 * weight, (up, weight)
    # The same as the floor's load from the last step, within the step between the two evaluations.
    assert abs(-sim.wall_loads()["zmin"][0][2] - up) < 1e-3 * weight


def test_a_vtk_series_written_from_a_callback_lists_every_snapshot(tmp_path):
    sim = sable.Simulation.from_dict(column(count=40, t_end=0.01), threads=1)
    series = sable.VtkSeries(tmp_path / "out")
    sim.run(steps=300, callback=series, every=100)
    names = [f"particles_{k:09d}.vtp" for k in (100, 200, 300)]
    assert [f for _, f in series.files] == names
    assert all('NumberOfPoints="40"' in (tmp_path / "out" / f).read_text() for f in names)
    pvd = (tmp_path / "out" / "particles.pvd").read_text()
    listed = re.findall(r'timestep="([^"]+)" part="0" file="([^"]+)"', pvd)
    assert [f for _, f in listed] == names
    assert all(abs(float(t) - s) < 1e-12 * s for (t, _), (s, _) in zip(listed, series.files))
    assert abs(series.files[-1][0] - 300 * 2.5e-6) < 1e-15


def test_numpy_values_in_a_dict_are_the_lists_they_hold():
    rng = np.random.default_rng(5)
    xyz = np.column_stack([rng.uniform(0.001, 0.011, 30), rng.uniform(0.001, 0.011, 30), 0.002 + 0.0015 * np.arange(30)])
    def scenario(positions, radius, count):
        d = one_sphere_on_a_floor()
        d["particles"] = [{"kind": "list", "positions": positions, "radius": radius, "material": "m"}]
        d["simulation"]["t_end"] = 1e-4 * count
        return d
    a = sable.Simulation.from_dict(scenario(xyz, np.float64(4e-4), np.int64(1)), threads=1)
    b = sable.Simulation.from_dict(scenario(xyz.tolist(), 4e-4, 1), threads=1)
    assert np.array_equal(a.positions, xyz) and a.checkpoint() == b.checkpoint()
    a.run()
    b.run()
    assert a.steps == b.steps == 500 and a.checkpoint() == b.checkpoint()
