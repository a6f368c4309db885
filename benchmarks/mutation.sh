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
# configuration is pyproject.toml's [tool.mutmut]; test files of its selection that do not exist in the copy are
# dropped (so an older revision can be measured).  MUTATION_CHILDREN (default 1) bounds the parallel mutants: the
# project's machine is shared.  Last lines: killed / survived / total and the score; `cd $MUTATION_DIR &&
# mutmut results` lists the survivors, `mutmut show <name>` shows one.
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
import re, sys, tomllib
from pathlib import Path
conf = tomllib.loads(Path(sys.argv[1]).read_text())["tool"]["mutmut"]
dest, only = Path(sys.argv[2]), sys.argv[3:]
if only:
    conf["only_mutate"] = only
conf["pytest_add_cli_args_test_selection"] = [t for t in conf["pytest_add_cli_args_test_selection"] if (dest / t).exists()]
text = re.sub(r"\n\[tool\.mutmut\]\n(?:(?!\n\[).)*", "\n", (dest / "pyproject.toml").read_text(), flags=re.S)
def val(v):
    return "[" + ", ".join(f'"{x}"' for x in v) + "]" if isinstance(v, list) else f'"{v}"'
text += "\n[tool.mutmut]\n" + "".join(f"{k} = {val(v)}\n" for k, v in conf.items())
(dest / "pyproject.toml").write_text(text)
print("mutating", conf["only_mutate"], "with", conf["pytest_add_cli_args_test_selection"], flush=True)
EOF
cd "$dir"
env -u PYTHONPATH mutmut run --max-children "$children" > mutmut-run.log 2>&1 || true
env -u PYTHONPATH mutmut export-cicd-stats > /dev/null 2>&1 || true
python - <<'EOF'
import json
s = json.load(open("mutants/mutmut-cicd-stats.json"))
k, sv, tot = s["killed"], s["survived"], s["total"]
other = {key: s[key] for key in s if key not in ("killed", "survived", "total") and s[key]}
print(f"killed {k}, survived {sv}, total {tot}, other {other}; score {k / max(1, k + sv):.1%} (killed / (killed + survived))")
EOF
env -u PYTHONPATH mutmut results 2>/dev/null | grep -E ": (survived|timeout|suspicious|segfault)" || true
