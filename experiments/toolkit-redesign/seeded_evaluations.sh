#!/usr/bin/env bash
# Seeded evaluations whose metrics.csv must stay byte-identical across a refactor (issue 28).
#
#   experiments/toolkit-redesign/seeded_evaluations.sh OUT [SRC]
#
# runs `asvdock evaluate` (60 episodes, seed 0) for every bundled agent, the classical controller on the
# nine thesis phases and the shield, current, fender, SSE, recoverable-phase and thesis-start options, with
# the package imported from SRC (default: this checkout's src). Run it on the old and the new code (e.g. a
# `git worktree` of the old commit as SRC) and compare: `for f in A/*/metrics.csv; do cmp $f B/${f#A/}; done`.
# Agents are named as before the versioned registry (2026-12-21); where SRC has the registry
# (asvdock/agents/registry.py) each old name is mapped to its versioned name, or to the file of a retired
# agent under experiments/retired-agents, so that both runs evaluate the same files.
set -u
out=$(realpath -m "$1"); mkdir -p "$out"
repo=$(cd "$(dirname "$0")/../.." && pwd)
export PYTHONPATH=${2:-$repo/src}
names=$(mktemp)
if [ -f "$PYTHONPATH/asvdock/agents/registry.py" ]; then
  python3 - "$PYTHONPATH/asvdock/data/agents/manifest.toml" "$repo" > "$names" <<'PY'
import sys, tomllib
table = tomllib.load(open(sys.argv[1], "rb"))
for row in table.get("agent", []):
    print(row.get("former_name") or row["name"], row["name"])
for row in table.get("retired", []):
    print(row["former_name"], f"{sys.argv[2]}/{row['file']}")
PY
fi
cd /tmp
mapped() { m=$(awk -v a="$1" '$1==a{print $2}' "$names" 2>/dev/null); echo "${m:-$1}"; }
ev() { name=$1; shift; asvdock evaluate "$@" --episodes 60 --seed 0 --out "$out/$name" > "$out/$name.log" 2>&1 || echo "FAIL $name" >> "$out/failures"; }
for a in LP1-a-smooth LP1-a-thesis LP1-a LP1-eta-smooth LP1-eta-thesis LP1-eta LP2-a-evolved LP2-a-thesis LP2-a \
         LP2-eta-evolved LP2-eta-thesis LP2-eta LP3-evolved LP3-precise LP3-thesis LP3 LP4-current-evolved LP4-current \
         LP4-evolved LP4-extended LP4-penalty-thesis LP4-penalty LP4-precise LP4-thesis LP4 LP5-evolved LP5-precise \
         LP5-replay LP5-thesis LP5; do
  ev "$a" "$(mapped "$a")"
done
for p in LP1-a LP1-eta LP2-a LP2-eta LP3 LP4 LP4-penalty LP4-extended LP5; do ev "classical-$p" classical --phase "$p"; done
ev LP4-shield "$(mapped LP4)" --shield
ev LP5-shield "$(mapped LP5)" --shield
ev LP3-shield "$(mapped LP3)" --shield
ev LP4-current-c "$(mapped LP4-current)" --current 0.25 45
ev LP3-fender "$(mapped LP3)" --fender-speed 0.1
ev LP5-sse "$(mapped LP5)" --sse --sse-mode gated
ev LP3-recov "$(mapped LP3)" --phase "$repo/experiments/training-studies/phases/LP3-recoverable.toml" --shield
ev LP4-thesis-states "$(mapped LP4)" --thesis-states
echo done > "$out/DONE"
