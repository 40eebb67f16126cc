#!/usr/bin/env bash
# Benchmarks fusebot's visibility-map integration against OctoMap (liboctomap-dev, 1.9.x) on the
# synthetic example scan (9 frames, 640×480 D415-like camera), and checks that both classify the
# workspace voxels the same way. Run by hand, not by CI:
#
#   scripts/bench-vs-octomap.sh
#
# Steps: install liboctomap-dev and g++ if missing (apt-get; needs root or sudo); build
# target/release/fusebot; build scripts/octomap_harness.cpp; then for each resolution make an
# example scan, map it with fusebot (multi- and single-threaded), export its points, insert them
# into an OctoMap OcTree and compare the two maps voxel by voxel.
#
# Environment:
#   BENCH_RESOLUTIONS  voxel edges to test, metres (default "0.025 0.01")
#   BENCH_RUNS         timing repetitions; the best (smallest) time is reported (default 3)
#   BENCH_TMP          working directory (default: a fresh mktemp -d, removed at exit)
#   BENCH_KEEP=1       keep the working directory
#   BENCH_MIN_AGREEMENT  if set (a percentage, e.g. 99.9), exit 3 when an agreement is below it
#
# Exits non-zero if any step fails.

set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
RESOLUTIONS=${BENCH_RESOLUTIONS:-"0.025 0.01"}
RUNS=${BENCH_RUNS:-3}
MIN_AGREEMENT=${BENCH_MIN_AGREEMENT:-}

die() {
    echo "bench-vs-octomap: $*" >&2
    exit 1
}

[[ "$RUNS" =~ ^[1-9][0-9]*$ ]] || die "BENCH_RUNS must be a positive integer, not '$RUNS'"

if [[ -n "${BENCH_TMP:-}" ]]; then
    TMP=$BENCH_TMP
    mkdir -p "$TMP"
else
    TMP=$(mktemp -d -t fusebot-octomap.XXXXXX)
    if [[ "${BENCH_KEEP:-0}" != 1 ]]; then
        trap 'rm -rf "$TMP"' EXIT
    fi
fi

# --- 1. OctoMap and a C++ compiler ---------------------------------------------------------------
if [[ ! -f /usr/include/octomap/octomap.h ]] || ! command -v g++ >/dev/null; then
    SUDO=()
    if [[ $(id -u) != 0 ]]; then
        command -v sudo >/dev/null || die "liboctomap-dev or g++ is missing and this is not root (no sudo either)"
        SUDO=(sudo)
    fi
    echo "== installing liboctomap-dev g++ (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    if ! "${SUDO[@]}" apt-get install -y liboctomap-dev g++ >"$TMP/apt.log" 2>&1; then
        "${SUDO[@]}" apt-get update >>"$TMP/apt.log" 2>&1 || { cat "$TMP/apt.log" >&2; die "apt-get update failed"; }
        "${SUDO[@]}" apt-get install -y liboctomap-dev g++ >>"$TMP/apt.log" 2>&1 ||
            { cat "$TMP/apt.log" >&2; die "apt-get install liboctomap-dev g++ failed"; }
    fi
fi
[[ -f /usr/include/octomap/octomap.h ]] || die "/usr/include/octomap/octomap.h is still missing"
OCTOMAP_VERSION=$(dpkg-query -W -f='${Version}' liboctomap-dev 2>/dev/null || echo unknown)

# --- 2. fusebot ------------------------------------------------------------------------------------
echo "== building fusebot (cargo build --release -p fusebot-cli)"
(cd "$ROOT" && cargo build --release -p fusebot-cli) || die "cargo build failed"
FUSEBOT="$ROOT/target/release/fusebot"
[[ -x "$FUSEBOT" ]] || die "$FUSEBOT was not built"

# --- 3. the OctoMap harness ------------------------------------------------------------------------
echo "== building the OctoMap harness"
HARNESS="$TMP/octomap_harness"
g++ -O3 -std=c++17 "$ROOT/scripts/octomap_harness.cpp" -loctomap -loctomath -o "$HARNESS" ||
    die "building scripts/octomap_harness.cpp failed"

# --- helpers ---------------------------------------------------------------------------------------
# The value of KEY in TOML section [SECTION], brackets and blanks removed ("-0.4,-0.3,0").
toml_field() { # FILE SECTION KEY
    awk -v sec="[$2]" -v key="$3" '
        /^[ \t]*\[/ { cur = $0; gsub(/[ \t]/, "", cur); next }
        cur == sec {
            line = $0; sub(/#.*/, "", line)
            split(line, kv, "=")
            k = kv[1]; gsub(/[ \t]/, "", k)
            if (k == key) { v = substr(line, index(line, "=") + 1); gsub(/[][ \t"]/, "", v); print v; exit }
        }' "$1"
}

# Smallest of the numbers on stdin.
best() { sort -g | head -n 1; }

# The "integration X ms" figure of a `fusebot map` output.
integration_ms() { sed -n 's/.*integration \([0-9.eE+-]*\) ms.*/\1/p' "$1" | tail -n 1; }

# `@ key value` lines of the harness output.
harness_value() { awk -v k="$2" '$1 == "@" && $2 == k { print $3 }' "$1"; }

fmt() { awk -v x="$1" -v f="$2" 'BEGIN { printf f, x }'; }

SUMMARY=()
BELOW=0

for R in $RESOLUTIONS; do
    tag=${R//./_}
    scan="$TMP/scan-$tag"
    vis="$TMP/vis-$tag.npy"
    pts="$TMP/pts-$tag"
    echo
    echo "== resolution $R m"

    # --- 4. the scan, fusebot's map, the exported points -------------------------------------------
    "$FUSEBOT" example --out "$scan" --camera d415 --resolution "$R" --force >"$TMP/example-$tag.log" ||
        { cat "$TMP/example-$tag.log" >&2; die "fusebot example failed"; }
    toml="$scan/scan.toml"
    IFS=, read -r MINX MINY MINZ <<<"$(toml_field "$toml" workspace min)"
    IFS=, read -r MAXX MAXY MAXZ <<<"$(toml_field "$toml" workspace max)"
    RES=$(toml_field "$toml" workspace resolution)
    MAXRANGE=$(toml_field "$toml" camera max_range)
    MAXRANGE=${MAXRANGE:-2.0}
    [[ -n "$MINZ" && -n "$MAXZ" && -n "$RES" ]] || die "$toml: cannot read [workspace] min/max/resolution"
    # Voxel counts as fusebot's GridSpec::from_bounds computes them (round if within 1e-6, else ceil).
    read -r NX NY NZ < <(awk -v r="$RES" -v a="$MINX" -v b="$MINY" -v c="$MINZ" -v A="$MAXX" -v B="$MAXY" -v C="$MAXZ" '
        function n(lo, hi,   x, k) { x = (hi - lo) / r; k = int(x + 0.5); if (x - k < 1e-6 && k - x < 1e-6) return k; return (x == int(x)) ? x : int(x) + 1 }
        BEGIN { print n(a, A), n(b, B), n(c, C) }')
    frames=$(ls "$scan"/frames/*.depth.png | wc -l)
    [[ "$frames" -gt 0 ]] || die "$scan has no frames"

    ms_mt=()
    ms_st=()
    for ((i = 1; i <= RUNS; i++)); do
        "$FUSEBOT" map "$scan" --out "$vis" >"$TMP/map-mt-$tag.log" || { cat "$TMP/map-mt-$tag.log" >&2; die "fusebot map failed"; }
        ms_mt+=("$(integration_ms "$TMP/map-mt-$tag.log")")
        RAYON_NUM_THREADS=1 "$FUSEBOT" map "$scan" --out "$vis" >"$TMP/map-st-$tag.log" ||
            { cat "$TMP/map-st-$tag.log" >&2; die "fusebot map (RAYON_NUM_THREADS=1) failed"; }
        ms_st+=("$(integration_ms "$TMP/map-st-$tag.log")")
    done
    for v in "${ms_mt[@]}" "${ms_st[@]}"; do
        [[ -n "$v" ]] || die "no 'integration X ms' in the output of fusebot map (see $TMP/map-*-$tag.log)"
    done
    echo "fusebot (last multi-threaded run): $(head -n 1 "$TMP/map-mt-$tag.log")"
    # The grid fusebot wrote must be the one we derived from scan.toml.
    if command -v jq >/dev/null; then
        shape=$(jq -r '.shape | map(tostring) | join(" ")' "${vis%.npy}.json")
        [[ "$shape" == "$NX $NY $NZ" ]] || die "grid shape from scan.toml ($NX $NY $NZ) disagrees with ${vis%.npy}.json ($shape)"
    fi

    rm -rf "$pts"
    "$FUSEBOT" export-points "$scan" --out "$pts" >"$TMP/export-$tag.log" ||
        { cat "$TMP/export-$tag.log" >&2; die "fusebot export-points failed"; }
    mapfile -t ptsfiles < <(ls "$pts"/*.points.bin)
    [[ ${#ptsfiles[@]} -eq "$frames" ]] || die "export-points wrote ${#ptsfiles[@]} files for $frames frames"

    # --- 5. OctoMap ----------------------------------------------------------------------------------
    om_total=()
    best_log=""
    best_total=""
    for ((i = 1; i <= RUNS; i++)); do
        log="$TMP/octomap-$tag-$i.log"
        OCTOMAP_MAXRANGE=$MAXRANGE "$HARNESS" "$RES" "$MINX" "$MINY" "$MINZ" "$NX" "$NY" "$NZ" "$vis" "${ptsfiles[@]}" >"$log" ||
            { cat "$log" >&2; die "octomap_harness failed"; }
        t=$(harness_value "$log" insert_total_ms)
        [[ -n "$t" ]] || die "no insert time in $log"
        om_total+=("$t")
        if [[ -z "$best_total" ]] || awk -v a="$t" -v b="$best_total" 'BEGIN { exit !(a < b) }'; then
            best_total=$t
            best_log=$log
        fi
    done
    grep -v '^@' "$best_log" | grep -v '^  frame '

    # --- 6. report -----------------------------------------------------------------------------------
    om_frames=$(harness_value "$best_log" frames)
    om_best=$best_total
    mt_best=$(printf '%s\n' "${ms_mt[@]}" | best)
    st_best=$(printf '%s\n' "${ms_st[@]}" | best)
    agree=$(harness_value "$best_log" agreement)
    agree_z=$(harness_value "$best_log" agreement_z_ge_0)
    voxels=$(harness_value "$best_log" voxels)
    read -r line < <(awk -v R="$R" -v f="$frames" -v om="$om_best" -v st="$st_best" -v mt="$mt_best" \
        -v a="$agree" -v az="$agree_z" -v g="${NX}x${NY}x${NZ}" -v vox="$voxels" '
        BEGIN {
            printf "%-6s %-11s %8d  %9.1f %7.1f  %9.1f %7.1f %6.1fx  %9.1f %7.1f %6.1fx  %9.4f%% %9.4f%%\n",
                R, g, vox, om, om / f, st, st / f, om / st, mt, mt / f, om / mt, 100 * a, 100 * az
        }')
    SUMMARY+=("$line")
    echo "best of $RUNS: octomap ${om_best} ms (runs: ${om_total[*]}); fusebot 1 thread ${st_best} ms (runs: ${ms_st[*]}); fusebot all threads ${mt_best} ms (runs: ${ms_mt[*]})"
    [[ "$om_frames" == "$frames" ]] || die "octomap inserted $om_frames frames, the scan has $frames"
    if [[ -n "$MIN_AGREEMENT" ]] && awk -v a="$agree" -v m="$MIN_AGREEMENT" 'BEGIN { exit !(100 * a < m) }'; then
        echo "agreement $(fmt "$agree" '%.7f') is below BENCH_MIN_AGREEMENT = $MIN_AGREEMENT %" >&2
        BELOW=1
    fi
done

echo
echo "== summary: $(nproc) CPUs, load average $(cut -d ' ' -f 1-3 /proc/loadavg); OctoMap $OCTOMAP_VERSION; best of $RUNS runs; times in ms (total over all frames, then per frame); frames per scan: $frames; OctoMap maxrange ${MAXRANGE} m"
printf '%-6s %-11s %8s  %9s %7s  %9s %7s %7s  %9s %7s %7s  %10s %10s\n' \
    "res_m" "grid" "voxels" "octomap" "/frame" "fb_1thr" "/frame" "speedup" "fb_all" "/frame" "speedup" "agreement" "agree_z>=0"
for l in "${SUMMARY[@]}"; do
    echo "$l"
done
if [[ "${BENCH_KEEP:-0}" == 1 || -n "${BENCH_TMP:-}" ]]; then
    echo "working files kept in $TMP"
fi
[[ $BELOW == 0 ]] || exit 3
