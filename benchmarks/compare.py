"""This tree and another git commit, benchmarked side by side in one run.

Run from the repository root::

    python benchmarks/compare.py --ref 05fcc48                 # core cases, 3 alternating rounds
    python benchmarks/compare.py --ref main --rounds 5 --only 'simulate_udds,autofit_*'
    python benchmarks/bench.py --baseline 05fcc48              # the same, through bench.py

The other commit's files are exported with ``git archive`` into a temporary folder (removed at the
end; the repository and its worktrees are not touched). Each round runs this harness
(benchmarks/bench.py) twice in fresh subprocesses, once with ``--root`` at the other commit's files
and once at this tree, swapping the order every round so that neither side always runs on a
warmer or quieter machine. A figure is each run's median time (CPU; see below for the browser cases),
then the best (or the median) round of each side. The per-second numpy baselines (``numpy_*``) run the
same code on both sides: their ratio shows how much the machine moved between runs, i.e. the noise.

Verdict per case, on the ratio REF/this: "better" at 1.10 or more, "same" from 0.90, else "WORSE". The
ratio is on CPU time when every run of the case measured it on both sides; else (the browser cases,
which time a browser and a server rather than this harness's process) on each run's own samples, wall
time or the server CPU the Tune cases collect, on both sides alike. It is taken on each side's best
round (``--verdict-on best``, the default) or on its median round (``--verdict-on median``); both are
printed. Why the best: on this machine a process's speed is bimodal for the microsecond cases. The same
numpy control in fresh processes of the same tree ran at 32 us in some and 48-50 us in others (memory
placement, not code), so three rounds' median can land on a slow process on one side only; noise only
ever adds time, and the best round of each side is the code's speed. Cases the other commit does not
have (or that fail there) are shown as "n/a". Browser cases are left out unless ``--browser`` is given
(they take minutes per round); run them apart from the core cases, whose processes they slow down.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
BENCH = REPO_ROOT / "benchmarks" / "bench.py"
#: The default selection: the core figures with their baselines, and the Tune rerun (AppTest).
DEFAULT_ONLY = (
    "simulate_udds,model_net_line,batch_1000,autofit_bmw,autofit_slowest,exact_fit_family,sweep_10k,"
    "fleet_catalogue,tune_rerun"
)
BETTER, WORSE = 1.10, 0.90


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _git(*args: str) -> str:
    out = subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True, text=True, timeout=120)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip() or f"git {' '.join(args)} failed")
    return out.stdout.strip()


def export_ref(ref: str, folder: Path) -> str:
    """Write the files of commit ``ref`` into ``folder`` (git archive); returns the full commit id."""
    commit = _git("rev-parse", "--verify", f"{ref}^{{commit}}")
    archive = folder / "ref.tar"
    with open(archive, "wb") as f:
        proc = subprocess.run(["git", "-C", str(REPO_ROOT), "archive", "--format=tar", commit], stdout=f, timeout=300)
    if proc.returncode != 0:
        raise RuntimeError(f"git archive {commit} failed")
    tree = folder / "tree"
    tree.mkdir()
    with tarfile.open(archive) as tar:
        tar.extractall(tree, filter="data")
    archive.unlink()
    return commit


def run_side(root: Path, only: str, quick: bool, timeout_scale: float, browser: bool, out: Path) -> dict:
    cmd = [sys.executable, str(BENCH), "--root", str(root), "--only", only, "--json", str(out)]
    cmd += ["--timeout-scale", str(timeout_scale)] + (["--quick"] if quick else [])
    env = dict(os.environ)
    if not browser:
        env["WILLANS_BENCH_NO_BROWSER"] = "1"
    env.pop("PYTHONPATH", None)  # the subprocess imports exactly the tree it was given
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600 * timeout_scale)
    if not out.exists():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
        return {"error": f"bench.py exited {proc.returncode}: {' | '.join(tail)}", "cases": []}
    return json.loads(out.read_text(encoding="utf-8"))


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def _median(values: list[float]) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def _fmt(seconds: float | None) -> str:
    if seconds is None:
        return "n/a"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
        if seconds >= scale or unit == "us":
            value = seconds / scale
            return f"{value:.{0 if value >= 100 else 1 if value >= 10 else 2}f} {unit}"
    return "n/a"


def _cpu(case: dict) -> float | None:
    """A run's median CPU time where it measured one (bench.py's ``compare_s`` rule: finite and above 0)."""
    value = case.get("median_cpu_s")
    return value if _finite(value) and value > 0 else None


def summarise(runs: dict[str, list[dict]], verdict_on: str = "best") -> list[dict]:
    """Per case and side: the median and the best over the rounds of each run's time; the verdict from the
    ratio of the ``verdict_on`` figures.

    One basis per case for both sides (as bench.py's ratios): CPU time when every good run on both sides
    measured it, else each run's own samples (``median_s``: wall time, or for the Tune cases the server
    CPU they collect), so a ratio never divides CPU time by wall time.
    """
    names: list[str] = []
    for side in runs.values():
        for payload in side:
            for case in payload.get("cases", []):
                if case["name"] not in names:
                    names.append(case["name"])
    rows = []
    for name in names:
        row: dict = {"name": name}
        good = {}
        for side, payloads in runs.items():
            cases = [c for p in payloads for c in p.get("cases", []) if c["name"] == name]
            good[side] = [c for c in cases if _finite(c.get("median_s")) and not c.get("error")]
            errors = [c.get("error") or c.get("skipped") for c in cases if c.get("error") or c.get("skipped")]
            row[f"{side}_error"] = errors[0] if errors and not good[side] else None
            row[f"{side}_runs"] = len(good[side])
            row["target_s"] = row.get("target_s") or next(
                (c.get("target_s") for c in cases if c.get("target_s") is not None), None
            )
            row["group"] = row.get("group") or next((c.get("group") for c in cases), "")
        runs_all = [c for side in good.values() for c in side]
        row["basis"] = "CPU" if runs_all and all(_cpu(c) is not None for c in runs_all) else "samples"
        for side, ok in good.items():
            values = [_cpu(c) if row["basis"] == "CPU" else c["median_s"] for c in ok]
            row[f"{side}_cpu_median"] = _median(values)
            row[f"{side}_cpu_best"] = min(values) if values else None
            row[f"{side}_cpu"] = row[f"{side}_cpu_{verdict_on}"]
            row[f"{side}_wall"] = _median([c["median_s"] for c in ok])
        for key, suffix in (("ratio", ""), ("ratio_median", "_median"), ("ratio_best", "_best")):
            ref, this = row.get(f"ref_cpu{suffix}"), row.get(f"this_cpu{suffix}")
            row[key] = ref / this if ref and this else None
        if row["ratio"] is None:
            row["verdict"] = "n/a"
        elif row["ratio"] >= BETTER:
            row["verdict"] = "better"
        elif row["ratio"] >= WORSE:
            row["verdict"] = "same"
        else:
            row["verdict"] = "WORSE"
        rows.append(row)
    return rows


def print_table(rows: list[dict], ref_label: str, this_label: str, rounds: int, verdict_on: str = "best") -> None:
    print(
        f"\nside by side, {rounds} alternating round(s); each run's median CPU time, the {verdict_on} round of "
        "each side (wall in brackets: median round); REF/this of the best and of the median rounds"
    )
    print(f"  REF  = {ref_label}\n  this = {this_label}\n")
    header = f"{'case':<20} {'REF':>22} {'this':>22} {'best':>6} {'median':>7}  verdict ({verdict_on})"
    print(header)
    print("-" * len(header))
    for r in rows:
        ref = f"{_fmt(r.get('ref_cpu'))} ({_fmt(r.get('ref_wall'))})" if r.get("ref_cpu") else "n/a"
        this = f"{_fmt(r.get('this_cpu'))} ({_fmt(r.get('this_wall'))})" if r.get("this_cpu") else "n/a"
        best = f"{r['ratio_best']:.2f}" if r.get("ratio_best") else "-"
        median = f"{r['ratio_median']:.2f}" if r.get("ratio_median") else "-"
        verdict = r["verdict"] + (" (control: same code both sides)" if r.get("group") == "baseline" else "")
        verdict += " (on the case's samples: wall or server time)" if r.get("basis") == "samples" else ""
        print(f"{r['name']:<20} {ref:>22} {this:>22} {best:>6} {median:>7}  {verdict}")
        for side in ("ref", "this"):
            if r.get(f"{side}_error"):
                print(f"    {side}: {str(r[f'{side}_error'])[:160]}")
    counted = [r for r in rows if r.get("group") != "baseline"]
    worse = [r["name"] for r in counted if r["verdict"] == "WORSE"]
    na = [r["name"] for r in counted if r["verdict"] == "n/a"]
    print("-" * len(header))
    print(
        f"{len(counted) - len(worse) - len(na)} of {len(counted)} figures the same or better than REF"
        + (f"; worse: {', '.join(worse)}" if worse else "")
        + (f"; not comparable: {', '.join(na)}" if na else "")
    )


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="compare.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ref", required=True, help="the git commit, branch or tag to compare with")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds (1-20, default 3)")
    parser.add_argument("--only", default=DEFAULT_ONLY, help=f"bench.py case names (default {DEFAULT_ONLY})")
    parser.add_argument("--quick", action="store_true", help="bench.py --quick on each side")
    parser.add_argument("--browser", action="store_true", help="include the browser cases (slow)")
    parser.add_argument("--timeout-scale", type=float, default=1.0, help="passed to bench.py")
    parser.add_argument("--json", type=Path, help="also write every run and the summary as JSON")
    parser.add_argument(
        "--verdict-on",
        choices=("best", "median"),
        default="best",
        help="judge on each side's best round (default; see above why) or on its median round",
    )
    args = parser.parse_args(argv)
    if not 1 <= args.rounds <= 20:
        parser.error(f"--rounds {args.rounds} is out of range; allowed 1 to 20")
    if not 0.1 <= args.timeout_scale <= 100:
        parser.error(f"--timeout-scale {args.timeout_scale:g} is out of range; allowed 0.1 to 100")
    folder = Path(tempfile.mkdtemp(prefix="willans-compare-"))
    try:
        try:
            commit = export_ref(args.ref, folder)
        except RuntimeError as exc:
            print(f"compare.py: error: cannot export {args.ref!r}: {exc}", file=sys.stderr)
            return 2
        ref_tree = folder / "tree"
        try:
            this_label = _git("describe", "--always", "--dirty") + " (this working tree)"
        except RuntimeError:
            this_label = str(REPO_ROOT)
        ref_label = f"{args.ref} = {commit[:12]}"
        runs: dict[str, list[dict]] = {"ref": [], "this": []}
        sides = {"ref": ref_tree, "this": REPO_ROOT}
        for round_no in range(args.rounds):
            order = ("ref", "this") if round_no % 2 == 0 else ("this", "ref")
            for side in order:
                print(f"round {round_no + 1}/{args.rounds}: {side} ...", flush=True)
                out = folder / f"{side}-{round_no}.json"
                payload = run_side(sides[side], args.only, args.quick, args.timeout_scale, args.browser, out)
                if payload.get("error"):
                    print(f"    {payload['error']}")
                runs[side].append(payload)
        rows = summarise(runs, args.verdict_on)
        print_table(rows, ref_label, this_label, args.rounds, args.verdict_on)
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(
                json.dumps({"ref": ref_label, "this": this_label, "rows": rows, "runs": runs}, indent=2) + "\n",
                encoding="utf-8",
            )
            print(f"results written to {args.json}")
        return 0
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
