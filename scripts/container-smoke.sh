#!/usr/bin/env bash
# Container smoke test (`make container-smoke`): build the top-level Dockerfile with podman on a Debian
# base made here, with no network inside the build's pip, run the image's default command (the batch in
# examples/batch.toml) with no network at all, and check the results and the report it wrote.
#
# Runs as root on a Debian bookworm machine (apt-get, debootstrap, rootful podman). Takes a few minutes.
#   PYTHON          interpreter that downloads the wheels (default python3; must be CPython 3.11, bookworm's)
#   ARENA_SMOKE_DIR scratch folder (default /tmp/arena-container-smoke); the results land in its results/
#   REBUILD_BASE=1  rebuild localhost/arena-base even if podman already has it
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
WORK="${ARENA_SMOKE_DIR:-/tmp/arena-container-smoke}"
BASE_IMAGE=localhost/arena-base
IMAGE=localhost/mprl-arena:smoke
IMAGE_UID=10001  # the Dockerfile's ARG UID: the non-root user that writes /results
WHEELHOUSE="$REPO/wheelhouse"

step() { printf '\n== %s\n' "$*"; }
die() { printf 'container-smoke: %s\n' "$*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || die "needs root (apt-get, debootstrap and rootful podman)"
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
    || die "$PYTHON is not Python 3.11; the wheels must match bookworm's python3 (set PYTHON=...)"
mkdir -p "$WORK"

step "tools: podman runc debootstrap"
if ! command -v podman >/dev/null || ! command -v runc >/dev/null || ! command -v debootstrap >/dev/null; then
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q podman runc debootstrap
fi
podman --version

step "base image $BASE_IMAGE: debootstrap minbase bookworm + python3 python3-venv"
if [ "${REBUILD_BASE:-0}" = 1 ] || ! podman image exists "$BASE_IMAGE"; then
    rm -rf "$WORK/rootfs"
    time debootstrap --variant=minbase --include=python3,python3-venv bookworm "$WORK/rootfs" \
        http://deb.debian.org/debian >"$WORK/debootstrap.log" 2>&1 \
        || die "debootstrap failed; see $WORK/debootstrap.log"
    tar -C "$WORK/rootfs" -c . | podman import - "$BASE_IMAGE"
    rm -rf "$WORK/rootfs"
else
    echo "reusing $BASE_IMAGE (REBUILD_BASE=1 rebuilds it)"
fi

step "wheelhouse $WHEELHOUSE: the project's dependencies as wheels, downloaded on the host"
# Inside the build pip cannot reach the package index here, so everything it needs comes from this folder:
# the runtime dependencies (pyproject.toml, torch pinned to the CPU build by constraints.txt) and the
# build backend for the project itself.
mapfile -t DEPENDENCIES < <("$PYTHON" -c '
import sys, tomllib
with open(sys.argv[1], "rb") as file:
    project = tomllib.load(file)
print("\n".join([*project["build-system"]["requires"], "wheel", *project["project"]["dependencies"]]))
' "$REPO/pyproject.toml")
"$PYTHON" -m pip download -q --only-binary=:all: -c "$REPO/constraints.txt" -d "$WHEELHOUSE" "${DEPENDENCIES[@]}"
echo "$(find "$WHEELHOUSE" -name '*.whl' | wc -l) wheels, $(du -sh "$WHEELHOUSE" | cut -f1)"

step "build $IMAGE from $BASE_IMAGE"
podman rmi --ignore "$IMAGE" >/dev/null  # the previous run's image would stay behind untagged (1.8 GB)
time podman --runtime runc build --network host --build-arg BASE="$BASE_IMAGE" -t "$IMAGE" "$REPO" \
    >"$WORK/build.log" 2>&1 || { tail -30 "$WORK/build.log"; die "build failed; see $WORK/build.log"; }
grep -q -- '--no-index --find-links /src/wheelhouse' "$WORK/build.log" || die "the build did not use the wheelhouse"
podman image prune -f --filter label=org.mprl-arena.stage=build >/dev/null  # the build stage: 2 GB, never reused
podman image inspect --format '{{.Size}}' "$IMAGE" | awk '{printf "image size %.2f GB\n", $1 / 1e9}'

step "run the default command (arena batch /config/batch.toml --out /results) with --network none"
# Without default_ulimits = [] the OCI runtime fails on setrlimit on this kind of machine.
printf '[containers]\ndefault_ulimits = []\n' >"$WORK/containers.conf"
OUT="$WORK/results"
rm -rf "$OUT"
mkdir -p "$OUT"
chown "$IMAGE_UID" "$OUT"
run_batch() {
    CONTAINERS_CONF="$WORK/containers.conf" podman --runtime runc run --rm --network none \
        -v "$OUT:/results" "$IMAGE"
}
time run_batch

step "check $OUT"
for file in results.sqlite report.html; do
    [ -s "$OUT/$file" ] || die "$file is missing or empty"
done
compgen -G "$OUT/*.json" >/dev/null || die "no JSON results in $OUT"
for json in "$OUT"/*.json; do
    [ -s "$json" ] || die "$json is empty"
done
grep -q '<table' "$OUT/report.html" || die "report.html has no table"
ls -l "$OUT"

step "rerun: resumes from results.sqlite"
run_batch | tee "$WORK/rerun.log"
grep -q 'resumed' "$WORK/rerun.log" || die "the rerun did not report resuming from the store"

echo
echo "container-smoke: OK (results in $OUT)"
