#!/bin/sh
# Our identification and MPC against GNU Octave, in one run (issue 7, BENCHMARKS.md "Against
# GNU Octave"):
#   1. order-4 identification on the replication's experiments: the workflow's identifyModel
#      against Octave's n4sid on the same low-passed data, both scored on the validation run;
#   2. the same on the EMPS data (tests/data/emps) via tools/compare_octave_n4sid.sh;
#   3. the identification suite (tests/core/ident/gen_ident_suite.py): ours (the default
#      pipeline, ident_suite, at the true order and with the order selected) beside Octave's
#      n4sid at the true order (its automatic order, n4sid(dat) without n, asks on stdin which
#      order to use and proposes n = 667 on resonance_zeta003: no usable anchor), fit and time
#      per case, the ratio ours / n4sid and issue 13's bound (<= 3x at N <= 10^4, <= 2x above);
#   4. every QP of the replication controller closing a 2 m step, with Table 1's limits and
#      constrained (duty +-30 %, rate +-3 %/sample): the controller's moves and core/mpc's
#      Hildreth against Octave's qp on the same H, f, A, b.
#   tools/compare_octave.sh [BUILD_DIR [REPLICATION_DIR]]
# BUILD_DIR defaults to build/host-release; without REPLICATION_DIR, `motorlab-cli replicate
# --device sim` (the paper's schedule, ~10 s) makes one. Skips (exit 0) without Octave or its
# control package (Debian: apt-get install octave octave-control). Not part of ctest.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
build=${1:-${BUILD_DIR:-$root/build/host-release}}
rep=${2:-}

if ! command -v octave-cli >/dev/null 2>&1; then
  echo "compare_octave: octave-cli not found (apt-get install octave octave-control); skipping"
  exit 0
fi
if ! octave-cli -q --eval "pkg load control" >/dev/null 2>&1; then
  echo "compare_octave: the Octave control package is not installed (octave-control); skipping"
  exit 0
fi
ninja -C "$build" octave_compare_dump ident_compare ident_suite motorlab-cli >/dev/null
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
if [ -z "$rep" ]; then
  rep="$tmp/replication"
  "$build/cli/motorlab-cli" replicate --device sim --out "$rep" >/dev/null 2>"$tmp/replicate.log" ||
    { cat "$tmp/replicate.log" >&2; exit 1; }
fi
[ -f "$rep/models/model.json" ] || { echo "compare_octave: $rep is not a replication folder" >&2; exit 1; }

echo "date: $(date -u +%Y-%m-%d)"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "octave: $(octave-cli --version 2>/dev/null | head -n1); control $(octave-cli -q --eval 'pkg load control; p = pkg("describe", "control"); disp(p{1}.version)' 2>/dev/null)"
echo "replication: $rep ($(sed -n 's/.*"schedule": "\(.*\)".*/\1/p' "$rep/metrics.json") schedule)"
mkdir -p "$tmp/dump"
"$build/tests/bench/octave/octave_compare_dump" "$rep" "$tmp/dump"
# (Octave 7.3 prints a spurious 'ignoring const execution_exception' line at exit: filtered.)
octave-cli -q "$here/compare_octave.m" "$tmp/dump" 2>&1 | grep -v 'execution_exception'
echo "EMPS (tests/data/emps):"
"$here/compare_octave_n4sid.sh" "$build" | grep -v '^machine:\|^octave: GNU'
echo "identification suite (n4sid at the true order; ours at the true order and with the order selected; least time of 5):"
# SUITE_DIR: another set in the suite's format (tests/bench/ident/gen_random_plants.py).
suite="${SUITE_DIR:-$build/tests/core/ident/suite}"
"$build/tests/bench/ident/ident_suite" "$suite" --csv --true-order --repeat 5 > "$tmp/ours_true.csv" || true
"$build/tests/bench/ident/ident_suite" "$suite" --csv --repeat 5 > "$tmp/ours_auto.csv" || true
octave-cli -q "$here/compare_octave_suite.m" "$suite" 2>&1 | grep -v 'execution_exception' > "$tmp/octave.csv"
python3 - "$suite/manifest.csv" "$tmp/ours_true.csv" "$tmp/ours_auto.csv" "$tmp/octave.csv" <<'PY'
import csv, sys
man = {r["name"]: r for r in csv.DictReader(open(sys.argv[1]))}
ours = {r[0]: r for r in csv.reader(open(sys.argv[2])) if r}
auto = {r[0]: r for r in csv.reader(open(sys.argv[3])) if r}
octv = {r[0]: r for r in csv.reader(open(sys.argv[4])) if r and r[0] in man}
fits = lambda row: " / ".join("diverges" if not float(x) > -1000 else "%.2f" % float(x) for x in row)
# Times: CPU [ms] (wall in brackets); the ratio is of CPU times, which other work on a shared
# machine moves far less than wall times.
print("| case | N | true fit | n4sid: fit (max abs z), CPU (wall) | ours, true order: fit, CPU (wall), ratio | ours, order selected: order, fit, CPU (wall), ratio | bound |")
print("| --- | --- | --- | --- | --- | --- | --- |")
missed, failed = [], []
for name, m in man.items():
    o, a, v = ours.get(name), auto.get(name), octv.get(name)
    if not o or not a or not v:
        print("| %s | missing |" % name); missed.append(name + " (missing)"); continue
    if v[1] == "error":
        print("| %s | %s | %s | fails: %s | %s, %.1f ms | %s: %s, %.1f ms | - |" % (
            name, m["n"], fits(m["true_fit"].split(";")), ",".join(v[2:]), fits(o[5:]),
            float(o[4]) * 1e3, a[1], fits(a[5:]), float(a[4]) * 1e3))
        failed.append(name); continue
    vw, vc = float(v[1]), float(v[2])
    ow, oc, aw, ac = (float(x) * 1e3 for x in (o[3], o[4], a[3], a[4]))
    stable = float(v[3]) < 1.0
    bound = 3.0 if int(m["n"]) <= 10000 else 2.0
    mark = lambda r: "%.2f%s" % (r, "" if r <= bound else " **over**")
    print("| %s | %s | %s | %s (%s%s), %.1f (%.1f) ms | %s, %.1f (%.1f) ms, %s | %s: %s, %.1f (%.1f) ms, %s | %gx |" % (
        name, m["n"], fits(m["true_fit"].split(";")), fits(v[4:]), v[3], "" if stable else ", unstable",
        vc, vw, fits(o[5:]), oc, ow, mark(oc / vc), a[1], fits(a[5:]), ac, aw, mark(ac / vc), bound))
    if ac / vc > bound: missed.append(name)
print("\ntime bound (CPU, order selected) met on %d of %d cases%s%s" % (
    len(man) - len(missed) - len(failed), len(man) - len(failed),
    (": not on " + ", ".join(missed)) if missed else "",
    ("; n4sid failed on " + ", ".join(failed)) if failed else ""))
PY
