#!/usr/bin/env bash
# Times plumb against Open3D and CloudCompare on the same generated files, in one run.
#
#   bash benches/peers.sh                  # 40 M points (and 10 M, 20 M for scaling), and the
#                                          # same 40 M over a denser site (ground 20 m out)
#   PEERS_POINTS=2000000 PEERS_SCALING=1000000 PEERS_SOR_POINTS=1000000 bash benches/peers.sh
#
# Environment (all optional):
#   PEERS_POINTS      main scan size, LAS and LAZ, georeferenced         (40000000)
#   PEERS_SCALING     extra LAS sizes for the scaling line, space-separated (10000000 20000000)
#   PEERS_SOR_POINTS  raw points for the SOR and CloudCompare -SS runs     (5000000)
#   PEERS_ICP_POINTS  raw points per ICP scan before 2 cm voxels           (2000000)
#   PEERS_DIR         work directory                                   (target/peers)
#   PEERS_VENV        Python venv with open3d and laspy                 (PEERS_DIR/venv)
#   PEERS_NO_INSTALL  set to skip apt-get/pip (peers already installed)
#
# Installs its peers itself (never needed by cargo test): Debian cloudcompare, xvfb, time;
# PyPI open3d and laspy[lazrs] in a venv under PEERS_DIR. Prints a table of wall time, stage time
# and peak RSS (from /usr/bin/time -v), then the ratios the site-scale issue asks for.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
POINTS=${PEERS_POINTS:-40000000}
SCALING=${PEERS_SCALING:-10000000 20000000}
SOR_POINTS=${PEERS_SOR_POINTS:-5000000}
ICP_POINTS=${PEERS_ICP_POINTS:-2000000}
WORK=${PEERS_DIR:-$ROOT/target/peers}
DATA=$WORK/data
VENV=${PEERS_VENV:-$WORK/venv}
RESULTS=$WORK/results.tsv
mkdir -p "$DATA"

install_peers() {
    if [ -n "${PEERS_NO_INSTALL:-}" ]; then return; fi
    if ! command -v CloudCompare >/dev/null || ! command -v xvfb-run >/dev/null || [ ! -x /usr/bin/time ]; then
        apt-get update -q
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q cloudcompare xvfb xauth time
    fi
    # Open3D's wheel links libusb, which a minimal Debian lacks (its import fails without it).
    if ! ldconfig -p | grep -q 'libusb-1.0.so.0'; then
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q libusb-1.0-0
    fi
    if [ ! -x "$VENV/bin/python" ]; then python3 -m venv "$VENV"; fi
    "$VENV/bin/python" -c 'import open3d, laspy, lazrs' 2>/dev/null ||
        "$VENV/bin/pip" install -q open3d 'laspy[lazrs]'
}

build_plumb() {
    (cd "$ROOT" && cargo build --release --quiet --bin plumb --example peer)
    PLUMB=$ROOT/target/release/plumb
    PEER=$ROOT/target/release/examples/peer
}

# run LABEL CMD...: times CMD with /usr/bin/time -v; appends LABEL, wall s, peak RSS kB, the
# stage seconds and extras from its RESULT line to results.tsv.
run() {
    local label=$1
    shift
    local log=$WORK/log.$(echo "$label" | tr ' /' '__')
    echo ">> $label: $*" >&2
    local rc=0
    /usr/bin/time -v "$@" >"$log.out" 2>"$log.err" || rc=$?
    # plumb check exits 1 for a completed check that found surfaces out of limits.
    if [ "$rc" -gt 1 ]; then
        echo "!! $label failed (exit $rc); see $log.err" >&2
        tail -5 "$log.err" >&2
        return 0
    fi
    local wall rss result secs extra
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$log.err" |
        awk -F: '{ if (NF == 3) print $1 * 3600 + $2 * 60 + $3; else print $1 * 60 + $2 }')
    rss=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$log.err")
    result=$(grep -h '^RESULT' "$log.out" | tail -1 || true)
    secs=$(echo "$result" | tr ' ' '\n' | awk -F= '$1 == "secs" {print $2}')
    extra=$(echo "$result" | tr ' ' '\n' | grep -E '^(points|voxels|kept|removed|rot_err_deg|trans_err_m|iterations|normals_tree_secs)=' | tr '\n' ' ' || true)
    if [ -z "$result" ]; then
        extra=$(grep -h '^stages:' "$log.out" || true)
        # CloudCompare's own figure: everything after start-up, loading included.
        secs=$(grep -ohE 'Processed finished in [0-9.]+' "$log.out" | awk '{print $4}' || true)
    fi
    printf '%s\t%s\t%s\t%s\t%s\n' "$label" "$wall" "$rss" "$secs" "$extra" >>"$RESULTS"
    printf '   %s: %.2f s wall, %d MiB peak %s\n' "$label" "$wall" $((rss / 1024)) "$extra" >&2
}

# CloudCompare needs a display even with -SILENT: offscreen Qt does (an array, so /usr/bin/time
# can run it).
CC=(env QT_QPA_PLATFORM=offscreen CloudCompare -SILENT -NO_TIMESTAMP -AUTO_SAVE OFF)

generate() {
    local n=$1
    if [ ! -f "$DATA/$n/las/scan.las" ] || [ ! -f "$DATA/$n/laz/scan.laz" ]; then
        echo ">> generating $n points (LAS + LAZ, georeferenced)" >&2
        "$PEER" gen "$DATA/$n" "$n" >&2
    fi
}

main() {
    install_peers
    build_plumb
    : >"$RESULTS"
    echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo); load $(cut -d' ' -f1-3 /proc/loadavg)" >&2

    for n in $SCALING $POINTS; do
        generate "$n"
        local d=$DATA/$n
        run "plumb decode las $n" "$PEER" decode "$d/las/scan.las"
        run "plumb check las $n" "$PLUMB" check --no-progress --design "$d/las/design.obj" \
            --zones "$d/las/zones.obj" --scan "$d/las/scan.las" --out "$d/las/out"
    done
    local d=$DATA/$POINTS
    run "plumb decode laz $POINTS" "$PEER" decode "$d/laz/scan.laz"
    run "plumb check laz $POINTS" "$PLUMB" check --no-progress --design "$d/laz/design.obj" \
        --zones "$d/laz/zones.obj" --scan "$d/laz/scan.laz" --out "$d/laz/out"
    run "plumb voxel las $POINTS" "$PEER" voxel "$d/las/scan.las"
    run "open3d readvoxel las $POINTS" "$VENV/bin/python" "$ROOT/benches/peers.py" readvoxel "$d/las/scan.las"
    run "open3d readvoxel laz $POINTS" "$VENV/bin/python" "$ROOT/benches/peers.py" readvoxel "$d/laz/scan.laz"

    # A denser site: the same building with the ground scanned 20 m out (about 3x the voxels):
    # what the memory budget is for. Its verdict should be the bench's.
    local site=$DATA/site_$POINTS
    [ -f "$site/las/scan.las" ] || "$PEER" gen-site "$site" "$POINTS" 20 >&2
    run "plumb check site $POINTS" "$PLUMB" check --no-progress --design "$site/las/design.obj" \
        --zones "$site/las/zones.obj" --scan "$site/las/scan.las" --out "$site/las/out"
    run "open3d readvoxel site $POINTS" "$VENV/bin/python" "$ROOT/benches/peers.py" readvoxel "$site/las/scan.las"

    local sor=$DATA/sor_$SOR_POINTS.ply
    [ -f "$sor" ] || "$PEER" gen-sor "$sor" "$SOR_POINTS" >&2
    run "plumb sor" "$PEER" sor "$sor" 16 2
    run "open3d sor" "$VENV/bin/python" "$ROOT/benches/peers.py" sor "$sor" 16 2
    run "cloudcompare sor" "${CC[@]}" -O "$sor" -SOR 16 2
    run "plumb voxel sor-file" "$PEER" voxel "$sor"
    run "cloudcompare ss-spatial sor-file" "${CC[@]}" -O "$sor" -SS SPATIAL 0.02

    local icp=$DATA/icp_$ICP_POINTS
    [ -f "$icp/icp_truth.txt" ] || "$PEER" gen-icp "$icp" "$ICP_POINTS" >&2
    run "plumb icp" "$PEER" icp "$icp/icp_src.ply" "$icp/icp_tgt.ply" "$icp/icp_truth.txt"
    run "open3d icp" "$VENV/bin/python" "$ROOT/benches/peers.py" icp "$icp/icp_src.ply" "$icp/icp_tgt.ply" "$icp/icp_truth.txt"
    run "cloudcompare icp" "${CC[@]}" -O "$icp/icp_src.ply" -O "$icp/icp_tgt.ply" -ICP

    echo
    "$VENV/bin/python" "$ROOT/benches/peers.py" summary "$RESULTS"
}

main "$@"
