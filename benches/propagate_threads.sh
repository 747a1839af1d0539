#!/usr/bin/env bash
# A/B of `brume smoke propagate` at one and two threads (8 lights at 128³, I/O included).
#
#   benches/propagate_threads.sh BASE NEW [ROUNDS] [SCENE]
#
# BASE, NEW: two brume binaries (e.g. target/brume-base, a copy of main's release build, and
# target/release/brume). ROUNDS (default 7) rounds, each running base t1, new t1, base t2,
# new t2 in that order (alternating, so a change of load hits all four alike). Prints per
# build and thread count the medians of wall, user and sys seconds and of the minor page
# faults (`/usr/bin/time -f "%e %U %S %R"`), then the t1/t2 wall ratio per build. Every
# output .npy of every run is compared (`cmp`) with base's 1-thread output; a difference
# stops the script with exit 1.
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: $0 BASE NEW [ROUNDS] [SCENE]" >&2
    exit 2
fi
BASE=$1
NEW=$2
ROUNDS=${3:-7}
SCENE=${4:-benches/scenes/opv128_8lights.toml}
TMP=$(mktemp -d "${TMPDIR:-/tmp}/propagate_threads.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
REF="$TMP/ref"
"$BASE" smoke propagate "$SCENE" --out "$REF" --threads 1 --quiet

run() { # build-name binary threads
    local out="$TMP/out_$1_$3"
    rm -rf "$out"
    /usr/bin/time -o "$TMP/t" -f "%e %U %S %R" "$2" smoke propagate "$SCENE" --out "$out" \
        --threads "$3" --quiet
    echo "$(cat "$TMP/t")" >>"$TMP/$1_t$3"
    for f in "$REF"/*.npy; do
        if ! cmp -s "$f" "$out/$(basename "$f")"; then
            echo "DIFFERENT: $1 --threads $3: $(basename "$f") differs from base --threads 1" >&2
            exit 1
        fi
    done
}

for r in $(seq "$ROUNDS"); do
    run base "$BASE" 1
    run new "$NEW" 1
    run base "$BASE" 2
    run new "$NEW" 2
done

median() { # file column
    awk -v c="$2" '{print $c}' "$1" | sort -g | awk '{a[NR]=$1} END {
        if (NR % 2) print a[(NR + 1) / 2]; else printf "%g\n", (a[NR / 2] + a[NR / 2 + 1]) / 2 }'
}

echo "scene $SCENE, $ROUNDS rounds, load before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf "%-5s %-7s %7s %7s %7s %9s\n" build threads wall user sys faults
for b in base new; do
    for t in 1 2; do
        printf "%-5s %-7s %7s %7s %7s %9s\n" "$b" "$t" "$(median "$TMP/${b}_t$t" 1)" \
            "$(median "$TMP/${b}_t$t" 2)" "$(median "$TMP/${b}_t$t" 3)" \
            "$(median "$TMP/${b}_t$t" 4)"
    done
done
for b in base new; do
    w1=$(median "$TMP/${b}_t1" 1)
    w2=$(median "$TMP/${b}_t2" 1)
    echo "$b: t1/t2 wall = $(awk -v a="$w1" -v b="$w2" 'BEGIN {printf "%.2f", a / b}')"
done
echo "all outputs identical to base --threads 1 (cmp)"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
