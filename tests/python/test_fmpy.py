"""The packaged FMU through fmpy: validation, a cycle with input signals against the
closed-form slider-crank, the Rust side's cycle.csv when present, and low-level use
(FMU2Slave) with state save/restore and serialization."""

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "target" / "fmu" / "PistonLubrication.fmu"

OMEGA_REF = 1680 * math.pi / 30  # rad/s
R, L = 0.072, 0.223  # crank radius, rod length [m] (reference engine)
STEP = math.radians(0.5) / OMEGA_REF  # 0.5 deg at 1680 rpm [s]
CYCLE = 4 * math.pi / OMEGA_REF  # 720 deg [s]


@pytest.fixture(scope="module")
def fmu():
    if not FMU.is_file():
        pytest.fail(f"{FMU} is missing: build it with `cargo run --release -p fmu-build`")
    return str(FMU)


def gas_force(theta):
    """Placeholder reference gas force [N] (same curve as examples/support/mod.rs)."""
    phi = np.mod(np.degrees(theta), 720.0)
    p = 8.9e6 * np.exp(-(((phi - 372.0) / 25.0) ** 2))
    return p * math.pi * 0.055**2


def slider_crank(theta, pin_x=0.0):
    """Pin height above the main bearing [m] and axial velocity per unit ω [m/(rad)] of
    the rigid slider-crank; `pin_x` [m] is the pin's lateral position (the piston's
    secondary motion moves it by tens of µm, which moves the pin by µm axially)."""
    s = R * np.sin(theta) + pin_x
    root = np.sqrt(L**2 - s**2)
    y = R * np.cos(theta) + root
    dy = -R * np.sin(theta) * (1 + R * np.cos(theta) / root)
    return y, dy


def test_validate_fmu_reports_no_problems(fmu):
    assert validate_fmu(fmu) == []
    md = read_model_description(fmu)
    assert md.coSimulation.modelIdentifier == "PistonLubrication"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert abs(float(md.defaultExperiment.stopTime) - CYCLE) < 1e-12
    names = {v.name: v for v in md.modelVariables}
    for n in ["crankSpeed", "gasForce", "sideForce", "frictionForce", "tilt", "crankTorque"]:
        assert n in names
    assert names["oilViscosity"].variability == "tunable"
    assert names["meshAxial"].type == "Integer"


def test_cycle_with_input_signals_follows_the_slider_crank(fmu):
    rpm = 2000.0
    omega = rpm * math.pi / 30
    h = math.radians(0.5) / omega
    n = 1440
    t = np.arange(n + 1) * h
    signals = np.zeros(n + 1, dtype=[("time", float), ("crankSpeed", float), ("gasForce", float)])
    signals["time"] = t
    signals["crankSpeed"] = omega
    signals["gasForce"] = gas_force(omega * t)
    res = simulate_fmu(
        fmu,
        stop_time=t[-1],
        output_interval=h,
        input=signals,
        output=["crankAngle", "pistonVelocity", "pistonPosition", "sideForce", "frictionForce", "tilt",
                "eccentricityTop", "eccentricityBottom"],
    )
    assert len(res) == n + 1
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name
    theta = res["crankAngle"]
    assert np.allclose(theta, omega * res["time"], rtol=0, atol=1e-9)
    assert abs(theta[-1] - 4 * math.pi) < 1e-9
    # The pin (37.3 mm below the skirt top of the 82.8 mm skirt) sits on the skirt axis.
    e_t, e_b = res["eccentricityTop"], res["eccentricityBottom"]
    pin_x = e_t + (e_b - e_t) * 0.0373 / 0.0828
    assert np.max(np.abs(pin_x)) > 1e-6  # there is secondary motion
    y, _ = slider_crank(theta, pin_x)
    # the pin height follows the slider-crank with the pin where the secondary motion put it
    assert np.max(np.abs(res["pistonPosition"] - y)) < 1e-7
    y, dy = slider_crank(theta)
    # pistonVelocity is the axial velocity of the centre of mass: it follows the rigid
    # slider-crank up to the lateral secondary motion's share (r sinθ/l)·ẋ_pin ≈ mm/s.
    assert np.max(np.abs(res["pistonVelocity"] - omega * dy)) < 5e-4 * R * omega


def test_crank_angle_integrates_a_varying_speed_held_over_each_step(fmu):
    n = 200
    h = STEP
    t = np.arange(n + 1) * h
    speed = OMEGA_REF * (1 + 0.2 * np.sin(2 * math.pi * t / (n * h)))
    signals = np.zeros(n + 1, dtype=[("time", float), ("crankSpeed", float), ("gasForce", float)])
    signals["time"], signals["crankSpeed"] = t, speed
    res = simulate_fmu(fmu, stop_time=t[-1], output_interval=h, input=signals, output=["crankAngle"])
    expected = np.concatenate([[0.0], np.cumsum(speed[:-1] * h)])
    assert np.max(np.abs(res["crankAngle"] - expected)) < 1e-9


def test_matches_the_rust_cycle_csv_when_present(fmu):
    # scripts/test.sh writes one with the README's main command and names it here.
    given = os.environ.get("PISTON_CYCLE_CSV")
    csv = Path(given) if given else ROOT / "results" / "cycle.csv"
    if given and not csv.is_file():
        pytest.fail(f"PISTON_CYCLE_CSV={given} does not exist")
    if not csv.is_file():
        pytest.skip("results/cycle.csv not written yet (bash scripts/cycle.sh)")
    data = np.genfromtxt(csv, delimiter=",", names=True)
    n = len(data) - 1
    # The README's main command writes the periodic cycle, not the start-up transient: it
    # closes on itself (e_t, e_b at 0 and 720 deg within 1 % of the 50 um clearance).
    clearance = 50e-6
    for name in ["eccentricityTop", "eccentricityBottom"]:
        assert abs(data[name][-1] - data[name][0]) < 0.01 * clearance, name
    assert abs(data["crankAngle_deg"][-1] - data["crankAngle_deg"][0] - 720.0) < 1e-6
    summary = csv.with_name("summary.json")
    cycles = json.loads(summary.read_text())["cycles"] if summary.is_file() else 1
    assert summary.is_file() and json.loads(summary.read_text())["periodic"]
    # fmpy replays the whole run from the start with the inputs the Rust driver set
    # (inputs.csv, every communication point t_k = k h), then the last cycle is compared.
    replay = np.genfromtxt(csv.with_name("inputs.csv"), delimiter=",", names=True)
    assert len(replay) == cycles * n + 1
    t = replay["time"]
    h = t[1]
    signals = np.zeros(len(t), dtype=[("time", float), ("crankSpeed", float), ("gasForce", float)])
    for name in signals.dtype.names:
        signals[name] = replay[name]
    res = simulate_fmu(
        fmu, stop_time=t[-1], output_interval=h, input=signals,
        output=["crankAngle", "pistonVelocity", "sideForce", "frictionForce", "tilt"],
    )[-(n + 1):]
    assert np.array_equal(res["time"], t[-(n + 1):])
    # Same FMU, same inputs, same communication points: fmpy and the fmi crate agree bit
    # for bit on every output of the state. (Outputs that feed through from gasForce are
    # not compared: simulate_fmu records them after fmi2DoStep, before it sets the next
    # input, so they show the gas force held over the step that ended there.)
    for name in ["crankAngle", "pistonVelocity", "sideForce", "frictionForce", "tilt"]:
        assert np.array_equal(res[name], data[name]), name


def _slave(unzipdir, md, name):
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


def _run(slave, t0, n, vrs):
    out, t = [], t0
    for _ in range(n):
        theta = slave.getReal([15])[0]
        slave.setReal([1, 2], [OMEGA_REF, float(gas_force(theta))])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        t += STEP
        out.append(slave.getReal(vrs))
    return np.array(out), t


def test_low_level_slave_restores_and_deserializes_state_exactly(fmu, tmp_path):
    md = read_model_description(fmu)
    unzipdir = extract(fmu, unzipdir=str(tmp_path / "fmu"))
    vrs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    a = _slave(unzipdir, md, "a")
    _, t = _run(a, 0.0, 180, vrs)
    state = a.getFMUstate()
    first, _ = _run(a, t, 180, vrs)
    a.setFMUstate(state)
    again, _ = _run(a, t, 180, vrs)
    assert np.array_equal(first, again)
    blob = a.serializeFMUstate(state)
    a.freeFMUstate(state)

    b = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
    b.instantiate()
    restored = b.deSerializeFMUstate(blob)
    b.setFMUstate(restored)
    moved, t_end = _run(b, t, 180, vrs)
    assert np.array_equal(first, moved)
    assert abs(b.getRealStatus(2) - t_end) < 1e-15  # fmi2LastSuccessfulTime
    b.freeFMUstate(restored)
    for s in (a, b):
        s.terminate()
        s.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)


def _start(md, name):
    return float(next(v for v in md.modelVariables if v.name == name).start)


def rigid_crank_torque(md, theta, omega, gas, friction, pin_x):
    """Crank torque [N.m] of the rigid crank-rod-piston mechanism at constant crank speed
    `omega`, by virtual work, written here independently of the Rust code: the piston pin
    held at the lateral position `pin_x` [m] (where the secondary motion put it), the gas
    force `gas` [N] along -y and the skirt friction `friction` [N] along +y on the piston,
    gravity on rod and piston. T = sum F.dr/dθ - sum (m a.dr/dθ + I φ'' dφ/dθ) with
    a = ω² d²r/dθ², derivatives by central differences in θ."""
    r, l = _start(md, "crankRadius"), _start(md, "rodLength")
    m2, i2, c2 = _start(md, "rodMass"), _start(md, "rodInertia"), _start(md, "rodComDistance")
    m3 = _start(md, "pistonMass")
    up = _start(md, "pinHeight") - _start(md, "comHeight")  # centre of mass above the pin
    g = _start(md, "gravity")
    assert _start(md, "pinOffset") == 0.0 and _start(md, "comOffset") == 0.0

    def coords(th):
        bx, by = -r * np.sin(th), r * np.cos(th)
        py = by + np.sqrt(l**2 - (pin_x - bx) ** 2)
        g2 = (bx + c2 / l * (pin_x - bx), by + c2 / l * (py - by))
        phi2 = np.arctan2(-(pin_x - bx), py - by)
        return np.array([g2[0], g2[1], phi2, py + up])  # rod x, y, angle; piston y

    d = 1e-4
    q0, qp, qm = coords(theta), coords(theta + d), coords(theta - d)
    dq = (qp - qm) / (2 * d)
    ddq = (qp - 2 * q0 + qm) / d**2
    acc = omega**2 * ddq
    applied = m2 * (-g) * dq[1] + (-gas + friction - m3 * g) * dq[3]
    inertia = m2 * (acc[0] * dq[0] + acc[1] * dq[1]) + i2 * acc[2] * dq[2] + m3 * acc[3] * dq[3]
    return applied - inertia


def test_crank_torque_follows_the_gas_force_set_at_the_same_instant(fmu, tmp_path):
    """Direct feedthrough (issue 11): set the inputs at t, read the outputs, step. The
    crank torque at t then matches the rigid mechanism with the gas force at t."""
    md = read_model_description(fmu)
    by_name = {v.name: v for v in md.modelVariables}
    declared = {u.variable.name: [d.name for d in (u.dependencies or [])] for u in md.outputs}
    for name in ["crankTorque", "rodForce", "mainBearingForceX", "mainBearingForceY",
                 "pistonAcceleration"]:
        assert declared[name] == ["gasForce"], (name, declared[name])
    for name in ["sideForce", "frictionForce", "tilt", "eccentricityTop", "crankAngle"]:
        assert declared[name] == [], (name, declared[name])
    # the reference engine's gas-force trace (`piston gas`, the library's synthetic
    # cylinder pressure, 80 bar at 372 deg), interpolated over the cycle
    piston = ROOT / "target" / "release" / "piston"
    if not piston.is_file():
        pytest.fail(f"{piston} is missing: cargo build --release")
    table = tmp_path / "gas.csv"
    subprocess.run([str(piston), "gas", "--out", str(table)], check=True)
    gas_table = np.genfromtxt(table, delimiter=",", names=True)

    def reference_gas(theta):
        return float(np.interp(np.mod(np.degrees(theta), 720.0), gas_table["crank_angle_deg"],
                               gas_table["gas_force_n"], period=720.0))

    unzipdir = extract(fmu, unzipdir=str(tmp_path / "fmu"))
    s = _slave(unzipdir, md, "feedthrough")
    vr = {n: by_name[n].valueReference for n in
          ["crankAngle", "crankTorque", "frictionForce", "eccentricityTop", "eccentricityBottom"]}
    a_p, l_s = _start(md, "pinHeight"), _start(md, "skirtLength")
    rows, t, previous_gas = [], 0.0, 0.0
    for _ in range(2 * 1440):
        theta = s.getReal([vr["crankAngle"]])[0]
        gas = reference_gas(theta)
        s.setReal([1, 2], [OMEGA_REF, gas])
        o = s.getReal([vr["crankTorque"], vr["frictionForce"], vr["eccentricityTop"],
                       vr["eccentricityBottom"]])
        rows.append((theta, gas, previous_gas, *o))
        previous_gas = gas
        s.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        t += STEP
    s.terminate()
    s.freeInstance()
    rows = np.array(rows[1440:])  # the second cycle
    theta, gas, held, torque, friction, e_t, e_b = rows.T
    pin_x = e_t + (e_b - e_t) * a_p / l_s
    ref = rigid_crank_torque(md, theta, OMEGA_REF, gas, friction, pin_x)
    ref_held = rigid_crank_torque(md, theta, OMEGA_REF, held, friction, pin_x)
    peak = np.max(np.abs(ref))
    worst = np.max(np.abs(torque - ref))
    worst_held = np.max(np.abs(torque - ref_held))
    print(f"crankTorque vs rigid mechanism at the same instant: {worst:.3f} N.m of {peak:.0f} "
          f"({100 * worst / peak:.4f} %); against the previous step's gas force "
          f"{100 * worst_held / peak:.2f} %")
    assert worst <= 1e-3 * peak
    # the check can fail: the gas force of the step before is visibly off
    assert worst_held > 1e-2 * peak
    shutil.rmtree(unzipdir, ignore_errors=True)
