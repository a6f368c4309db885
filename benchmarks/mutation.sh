#!/usr/bin/env bash
# Mutation testing of the trusted core (issue 20): mutmut over ppmc_verify/checker/ and ppmc_verify/verdicts.py.
#
#   pip install -e '.[mutation]'
#   benchmarks/mutation.sh                                   # every file of [tool.mutmut] only_mutate
#   benchmarks/mutation.sh ppmc_verify/checker/exact.py      # one file (a glob works too)
#   nohup benchmarks/mutation.sh > /tmp/mutation.log 2>&1 &  # it takes minutes to an hour: run it in the background
#
# The tree (tracked and untracked, not ignored files; or `git archive $MUTATION_REV` when that is set) is copied to
# $MUTATION_DIR (default /tmp/ppmc-mutation), so the checkout is never mutated and a rerun is incremental.  The
# configuration is pyproject.toml's [tool.mutmut]; when every file given has an entry in [tool.ppmc-mutation.tests],
# the union of those entries is the test selection instead (a fast, targeted one per module) and the entries of
# [tool.ppmc-mutation.deselect] are deselected too.  A test file of the selection that does not exist in the copy is
# written there empty, so the selection -- and mutmut's cache -- stays the same when the file is added: measure
# "before" into a fresh $MUTATION_DIR, add the kill tests, rerun into the same directory, and mutmut re-tests only the
# survivors of the functions the new tests reach ("after").  MUTATION_CHILDREN (default 1) bounds the parallel mutants: the
# project's machine is shared.  Last lines: killed / survived / total and the score; `cd $MUTATION_DIR &&
# mutmut results` lists the survivors, `mutmut show <name>` shows one.
#
# MUTATION_TESTS="tests/a.py ...": this test selection instead of the configured one (the kill file alone gives a
# lower bound of the "after" score of a whole file quickly: adding the old tests can only kill more).
# MUTATION_WITHOUT="tests/a.py tests/b.py": those test files are written empty in the copy ("before" measured on the
# current code without its new kill tests).  MUTATION_SAMPLE=N (MUTATION_SEED, default 1): only a seeded random
# sample of N of the generated mutants is run (for a module whose every mutant would take hours: the score is then
# an estimate, killed / (killed + survived) over the sample; the names are in $MUTATION_DIR/sample.txt).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
dir=${MUTATION_DIR:-/tmp/ppmc-mutation}
children=${MUTATION_CHILDREN:-1}
mkdir -p "$dir"
if [ -n "${MUTATION_REV:-}" ]; then
    git -C "$root" archive "$MUTATION_REV" | tar -xf - -C "$dir"
else
    (cd "$root" && git ls-files -co --exclude-standard -z | tar --null -cf - -T -) | tar -xf - -C "$dir"
fi
python - "$root/pyproject.toml" "$dir" "$@" <<'EOF'
import os, re, sys, tomllib
from pathlib import Path
conf = tomllib.loads(Path(sys.argv[1]).read_text())["tool"]["mutmut"]
dest, only = Path(sys.argv[2]), sys.argv[3:]
own = tomllib.loads(Path(sys.argv[1]).read_text())["tool"].get("ppmc-mutation", {})
if only:
    conf["only_mutate"] = only
    per = own.get("tests", {})
    if all(f in per for f in only):
        conf["pytest_add_cli_args_test_selection"] = list(dict.fromkeys(t for f in only for t in per[f]))
        for f in only:
            for test in own.get("deselect", {}).get(f, []):
                conf["pytest_add_cli_args"] += ["--deselect", test]
if os.environ.get("MUTATION_TESTS"):  # an explicit selection (e.g. the kill file alone: a lower bound of "after")
    conf["pytest_add_cli_args_test_selection"] = os.environ["MUTATION_TESTS"].split()
for t in (t.split("::")[0] for t in conf["pytest_add_cli_args_test_selection"]):  # a node id names its file
    if not (dest / t).exists():
        (dest / t).write_text('"""Placeholder: this test file does not exist in the measured tree."""\n')
text = re.sub(r"\n\[tool\.mutmut\]\n(?:(?!\n\[).)*", "\n", (dest / "pyproject.toml").read_text(), flags=re.S)
def val(v):
    return "[" + ", ".join(f'"{x}"' for x in v) + "]" if isinstance(v, list) else f'"{v}"'
text += "\n[tool.mutmut]\n" + "".join(f"{k} = {val(v)}\n" for k, v in conf.items())
(dest / "pyproject.toml").write_text(text)
print("mutating", conf["only_mutate"], "with", conf["pytest_add_cli_args_test_selection"], flush=True)
EOF
for t in ${MUTATION_WITHOUT:-}; do
    printf '"""Left out of this measurement (MUTATION_WITHOUT)."""\n' > "$dir/$t"
done
cd "$dir"
if [ -n "${MUTATION_SAMPLE:-}" ]; then
    # generate the mutants (and mutmut's stats run) without running one, then run the sample only
    env -u PYTHONPATH mutmut run --max-children "$children" "no-such-mutant" > mutmut-generate.log 2>&1 || true
    python - "$MUTATION_SAMPLE" "${MUTATION_SEED:-1}" > sample.txt <<'EOF'
import random, re, sys
from pathlib import Path
names = set()
for f in Path("mutants/ppmc_verify").rglob("*.py"):
    mod = ".".join(f.relative_to("mutants").with_suffix("").parts)
    names |= {f"{mod}.{m}" for m in re.findall(r"^\s*def (x\S*?__mutmut_\d+)\(", f.read_text(), flags=re.M)}
for n in sorted(random.Random(int(sys.argv[2])).sample(sorted(names), min(int(sys.argv[1]), len(names)))):
    print(n)
EOF
    echo "running a sample of $(wc -l < sample.txt) mutants (seed ${MUTATION_SEED:-1}): $dir/sample.txt"
    # shellcheck disable=SC2046  # one name per line, no spaces
    env -u PYTHONPATH mutmut run --max-children "$children" $(cat sample.txt) > mutmut-run.log 2>&1 || true
else
    env -u PYTHONPATH mutmut run --max-children "$children" > mutmut-run.log 2>&1 || true
fi
env -u PYTHONPATH mutmut export-cicd-stats > /dev/null 2>&1 || true
python - <<'EOF'
import json
s = json.load(open("mutants/mutmut-cicd-stats.json"))
k, sv, tot = s["killed"], s["survived"], s["total"]
other = {key: s[key] for key in s if key not in ("killed", "survived", "total") and s[key]}
print(f"killed {k}, survived {sv}, total {tot}, other {other}; score {k / max(1, k + sv):.1%} (killed / (killed + survived))")
EOF
env -u PYTHONPATH mutmut results 2>/dev/null | grep -E ": (survived|timeout|suspicious|segfault)" || true
