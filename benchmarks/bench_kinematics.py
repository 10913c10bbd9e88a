"""Time forward and inverse kinematics of the IRB120 per pose.

Prints a table (median, min, max over repeats, per pose) and writes
``benchmarks/results/kinematics.json`` atomically, with the machine and the
package versions. Also records the accuracies that go with the figures
(closed form vs Pinocchio, IK round trip). No timing is asserted.

    .venv/bin/python benchmarks/bench_kinematics.py [--repeats 15] [--batch 10000]
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from irb120_adapt import load_irb120
from irb120_adapt.dh import dh_angles_from_q, dh_forward
from irb120_adapt.kinematics import IKSolutions, fk, fk_closed_form, fk_dh, fk_dh_batch, ik, ik_batch, ik_nearest
from irb120_adapt.report import write_json_atomic

RESULTS = Path(__file__).resolve().parent / "results" / "kinematics.json"


def _time(fn: Callable[[], object], calls: int, per_call: int, repeats: int) -> dict[str, float]:
    """Per-pose time [us] of ``fn`` (which handles ``per_call`` poses), over ``repeats`` runs of ``calls`` calls."""
    fn()  # warm up (caches, first allocation)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / (calls * per_call) * 1e6)
    return {"median_us": statistics.median(samples), "min_us": min(samples), "max_us": max(samples)}


def _read_all(sols: IKSolutions) -> object:
    return sols.q, sols.theta, sols.within_limits, sols.elbow_singular, sols.wrist_singular


def _versions() -> dict[str, str]:
    out = {}
    for name in ("irb120_adapt", "numpy", "pin"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["pinocchio (module)"] = pin.__version__
    return out


def _machine() -> dict[str, object]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "load_average_1_5_15": load,
    }


def _write_atomic(path: Path, payload: dict[str, object]) -> None:
    write_json_atomic(path, payload)


def main(argv: list[str] | None = None) -> dict[str, object]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed runs per case (default 15)")
    parser.add_argument("--batch", type=int, default=10_000, help="poses per batched call (default 10000)")
    parser.add_argument("--calls", type=int, default=2000, help="calls per run of single-pose cases")
    parser.add_argument("--seed", type=int, default=20261214)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    robot = load_irb120()
    rng = np.random.default_rng(args.seed)
    Q = rng.uniform(robot.q_lower, robot.q_upper, (args.batch, 6))
    TH = dh_angles_from_q(robot.dh, Q)
    Ts = fk_closed_form(robot, Q)
    q, th, T = Q[0], TH[0], Ts[0]
    T_se3 = pin.SE3(T)
    fid = robot.tool_frame_id
    model, data = robot.model, robot.data

    def pin_raw() -> None:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)

    R, C, N = args.repeats, args.calls, args.batch
    cases: list[tuple[str, Callable[[], object], int, int]] = [
        ("FK closed form fk_dh (one pose, D-H angles)", lambda: fk_dh(th), C, 1),
        ("FK closed form fk_closed_form (one pose, q -> T_base_tool0)", lambda: fk_closed_form(robot, q), C, 1),
        ("FK generic D-H product dh_forward (one pose)", lambda: dh_forward(robot.dh, th), C // 4, 1),
        ("FK Pinocchio fk (one pose, -> pin.SE3)", lambda: fk(robot, q), C, 1),
        ("FK Pinocchio raw forwardKinematics + updateFramePlacement", pin_raw, C, 1),
        (f"FK closed form fk_dh_batch ({N} poses)", lambda: fk_dh_batch(TH), 3, N),
        (f"FK closed form fk_closed_form batch ({N} poses)", lambda: fk_closed_form(robot, Q), 3, N),
        ("IK ik, all solutions (one pose, 4x4 array)", lambda: ik(robot, T), C, 1),
        ("IK ik, all solutions (one pose, pin.SE3)", lambda: ik(robot, T_se3), C, 1),
        # theta and the flag arrays of an ik() result are built on first access: this case pays for them.
        ("IK ik, all solutions + read theta and flags (one pose)", lambda: _read_all(ik(robot, T)), C, 1),
        ("IK ik, all solutions with q_near (one pose)", lambda: ik(robot, T, q_near=q), C, 1),
        ("IK ik_nearest (one pose)", lambda: ik_nearest(robot, T, q), C, 1),
        (f"IK ik_batch, all solutions ({N} poses)", lambda: ik_batch(robot, Ts), 3, N),
        (f"IK ik_batch with q_near per pose ({N} poses)", lambda: ik_batch(robot, Ts, q_near=Q), 1, N),
    ]
    results = []
    for name, fn, calls, per_call in cases:
        r = _time(fn, max(calls, 1), per_call, R)
        results.append({"case": name, "poses_per_call": per_call, **r})

    # Accuracies that go with the timings.
    T_pin = np.stack([fk(robot, qq).homogeneous for qq in Q])
    fk_err = float(np.abs(Ts - T_pin).max())
    b = ik_batch(robot, Ts)
    T_back = fk_closed_form(robot, b.q[b.valid])
    ik_err = float(np.abs(T_back - np.repeat(Ts, b.valid.sum(axis=1), axis=0)).max())
    accuracy = {
        "fk_closed_form_vs_pinocchio_max_abs": fk_err,
        "ik_batch_round_trip_max_abs": ik_err,
        "poses": N,
        "solutions_per_pose_mean": float(b.valid.sum(axis=1).mean()),
        "solutions_within_limits_per_pose_mean": float(b.within_limits.sum(axis=1).mean()),
    }

    single = {r["case"]: r["median_us"] for r in results}
    ref = single["FK Pinocchio fk (one pose, -> pin.SE3)"]
    width = max(len(r["case"]) for r in results)
    print(f"{'case':<{width}}  {'median':>9}  {'min':>9}  {'max':>9}  {'vs pin fk':>9}   [us per pose]")
    for r in results:
        print(
            f"{r['case']:<{width}}  {r['median_us']:9.3f}  {r['min_us']:9.3f}  {r['max_us']:9.3f}"
            f"  {r['median_us'] / ref:9.2f}"
        )
    print(f"closed form vs Pinocchio, max |dT| over {N} poses: {fk_err:.2e}")
    print(f"IK round trip, max |FK(q_sol) - T| over {N} poses: {ik_err:.2e}")

    payload: dict[str, object] = {
        "benchmark": "kinematics",
        "created": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "parameters": {"repeats": R, "calls": C, "batch": N, "seed": args.seed},
        "machine": _machine(),
        "versions": _versions(),
        "unit": "microseconds per pose",
        "results": results,
        "accuracy": accuracy,
    }
    _write_atomic(args.out, payload)
    print(f"wrote {args.out}")
    return payload


if __name__ == "__main__":
    main()
