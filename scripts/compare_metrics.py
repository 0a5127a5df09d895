"""Run every packaged experiment at its defaults and compare the metrics with an earlier run.

``python scripts/compare_metrics.py --out out/metrics_now`` writes ``<name>.json`` (the
metrics of ``flapwing run <name>`` without figures) for e1-e9; with ``--against DIR`` it then
compares each with ``DIR/<name>.json`` and exits 1 on the first difference. Behaviour-preserving
refactors are checked this way: the metrics must be identical, not merely close, except for the
keys that measure the machine (wall time, real-time factor).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

# Keys that measure the run's machine, not its result.
MACHINE_KEYS = {"wall_time_s", "real_time_factor", "loop_wall_time_s"}


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in MACHINE_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _differences(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                yield f"{path}.{key}: only in {'before' if key in a else 'now'}"
            else:
                yield from _differences(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            yield from _differences(x, y, f"{path}[{i}]")
    elif a != b:
        yield f"{path}: before {a!r}, now {b!r}"


def main(argv=None) -> int:
    """Run the experiments, write their metrics, compare; 1 when any differs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for <name>.json")
    parser.add_argument("--against", type=Path, help="an earlier --out folder to compare with")
    parser.add_argument("names", nargs="*", help="experiments (default: every packaged one)")
    args = parser.parse_args(argv)

    from flapwing_pin import experiment_names, run_experiment

    args.out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for name in args.names or experiment_names():
        with tempfile.TemporaryDirectory() as tmp:
            run = run_experiment(name, out_dir=Path(tmp) / name, progress=False, figures=False)
        metrics = _strip(json.loads(json.dumps(run.metrics)))
        (args.out / f"{name}.json").write_text(json.dumps(metrics, indent=1, sort_keys=True))
        line = f"{name}: {run.result.status}"
        if args.against is not None:
            before = json.loads((args.against / f"{name}.json").read_text())
            diffs = list(_differences(before, metrics))
            line += f", {'identical' if not diffs else f'{len(diffs)} differences'}"
            for diff in diffs[:20]:
                line += f"\n  {diff}"
            failed += bool(diffs)
        print(line, flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
