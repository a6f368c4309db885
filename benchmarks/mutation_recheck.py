"""Re-run the survivors of a finished ``benchmarks/mutation.sh`` run against new kill tests, in one process.

    python benchmarks/mutation_recheck.py [--partial] [--timeouts] $MUTATION_DIR tests/test_mutation_kills_verdicts.py [more tests]

A survivor of the "before" run passed every old test of the selection; this script activates each survivor in turn
(mutmut's own switch, ``set_mutant_under_test``, on the mutated copy in ``$MUTATION_DIR/mutants``) and runs only the
given test files on it (``pytest.main``, in process: no interpreter start per mutant).  A non-zero pytest exit is a
kill.  After = the before run's killed + the survivors killed here (adding tests cannot revive a killed mutant).
The mutmut whole-file rerun (benchmarks/mutation.sh into the same directory) gives the same numbers, slower: every
re-tested survivor then re-runs the old tests' fixtures too.  Prints one line per survivor (``killed``/``survived``)
and the totals; writes ``$MUTATION_DIR/recheck.json``.  ``--partial``: the before run was stopped (a rerun of
mutation.sh into the same directory resumes it); the survivors found so far are re-run, the unchecked are counted.
``--timeouts``: the mutants mutmut stopped at its timeout (neither killed nor survived; on a loaded machine many are
only slow) are re-run too, each under an alarm of ALARM_SECONDS, and counted apart.  ``--deselect NODE`` (repeatable):
passed to pytest (a module's configured deselections).  ``--shard K/N``: only the K-th of N interleaved slices of
the mutants to re-run (run N processes side by side on N cores), written to ``recheck.K-of-N.json``; the totals of a
sharded run are then those of its slice: add the slices' ``result`` maps up.  ``--names FILE``: only the mutants named
there (a name per line; ``name: survived`` lines of an earlier recheck's output work as they are).

Whole-file "after" in two passes (a kill file's mutant is killed by the whole suite too, so only its survivors need
the slow old tests): ``MUTATION_TESTS=tests/<kill file> benchmarks/mutation.sh <module>`` into a fresh directory,
then this script on that directory with the module's configured test selection (and deselections).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path


ALARM_SECONDS = 300


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--partial", action="store_true")
    ap.add_argument("--timeouts", action="store_true")
    ap.add_argument("--deselect", action="append", default=[])
    ap.add_argument("--shard", default="1/1")
    ap.add_argument("--names", help="a file of mutant names (one per line, e.g. the survivors of an earlier recheck): "
                    "only those are re-run")
    ap.add_argument("mdir")
    ap.add_argument("tests", nargs="+")
    args = ap.parse_args(argv)
    partial, retry_timeouts = args.partial, args.timeouts
    shard, nshards = (int(x) for x in args.shard.split("/"))
    if not 1 <= shard <= nshards:
        raise SystemExit(f"--shard {args.shard}: K/N with 1 <= K <= N")
    mdir = Path(args.mdir).resolve()
    tests = [str(Path(t).resolve()) for t in args.tests]
    extra = [f"--deselect={d}" for d in args.deselect]
    os.environ.pop("PYTHONPATH", None)
    sys.path.insert(0, str(mdir / "mutants"))
    os.chdir(mdir)
    import pytest
    from mutmut.mutation.trampoline import set_mutant_under_test

    import ppmc_verify

    if not ppmc_verify.__file__.startswith(str(mdir / "mutants")):
        raise SystemExit(f"ppmc_verify imports from {ppmc_verify.__file__}, not the mutated copy")
    before: dict[str, int | None] = {}
    for meta in (mdir / "mutants").rglob("*.py.meta"):
        before.update(json.loads(meta.read_text())["exit_code_by_key"])
    pending = [k for k, v in before.items() if v is None]
    if pending and not partial:
        raise SystemExit(f"{len(pending)} mutants not checked yet: let benchmarks/mutation.sh finish first")
    survivors = sorted(k for k, v in before.items() if v == 0)
    untested = sorted(k for k, v in before.items() if v == 33)  # "no tests": no old test reached the function
    # a mutmut timeout (any other exit code) is neither killed nor survived; re-run with the new tests and an alarm
    timeouts = sorted(k for k, v in before.items() if v not in (0, 1, 33, None)) if retry_timeouts else []
    killed_before = sum(v == 1 for v in before.values())
    if args.names:
        keep = {ln.strip().split(": ")[0] for ln in Path(args.names).read_text().splitlines() if ln.strip()}
        survivors, untested, timeouts = ([n for n in x if n in keep] for x in (survivors, untested, timeouts))
    if nshards > 1:
        survivors, untested, timeouts = (x[shard - 1::nshards] for x in (survivors, untested, timeouts))
    set_mutant_under_test("")
    if pytest.main([*tests, *extra, "-q", "-p", "no:cacheprovider", "-n", "0"]) != 0:
        raise SystemExit("the new tests fail on the unmutated code")
    result: dict[str, str] = {}

    def alarm(signum: int, frame: object) -> None:
        raise TimeoutError("mutant still running after the alarm")

    signal.signal(signal.SIGALRM, alarm)
    for name in survivors + untested + timeouts:
        set_mutant_under_test(name)
        signal.alarm(ALARM_SECONDS if name in timeouts else 0)
        try:
            rc = pytest.main([*tests, *extra, "-x", "-q", "-p", "no:cacheprovider", "-n", "0", "--no-header", "--tb=no", "-p",
                              "no:warnings"])
            outcome = "killed" if rc != 0 else "survived"
        except TimeoutError:
            outcome = "timeout"
        finally:
            signal.alarm(0)
        result[name] = outcome
        print(f"{name}: {outcome}", flush=True)
    set_mutant_under_test("")
    k_new = sum(result[n] == "killed" for n in survivors)
    k_untested = sum(result[n] == "killed" for n in untested)
    k, s = killed_before + k_new, len(survivors) - k_new
    print(f"unchecked (before run stopped): {len(pending)}; no tests before: {len(untested)}, killed now {k_untested}")
    print(f"before: killed {killed_before}, survived {len(survivors)}, score {killed_before / max(1, killed_before + len(survivors)):.1%}")
    print(f"after: killed {k}, survived {s}, score {k / max(1, k + s):.1%} (killed / (killed + survived))")
    k2, s2 = k + k_untested, s + len(untested) - k_untested
    print(f"after, the no-tests mutants counted too: killed {k2}, survived {s2}, score {k2 / max(1, k2 + s2):.1%}")
    if timeouts:
        kt = sum(result[n] == "killed" for n in timeouts)
        print(f"timeouts before: {len(timeouts)}, killed now {kt}, survived {sum(result[n] == 'survived' for n in timeouts)}"
              f", still running at the alarm {sum(result[n] == 'timeout' for n in timeouts)}")
    out = "recheck.json" if nshards == 1 else f"recheck.{shard}-of-{nshards}.json"
    (mdir / out).write_text(json.dumps({"tests": args.tests, "deselect": args.deselect, "shard": args.shard,
                                        "result": result}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
