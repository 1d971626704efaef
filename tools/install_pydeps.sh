#!/bin/bash
# Install tools/pydeps.txt (onnxruntime, onnx, ...) into the workspace's private folder WS/pydeps with
# /usr/bin/python3's pip, --no-deps (never a second numpy). The workspace's setup.bash puts the folder on
# PYTHONPATH (env-hooks/50.map_tracking_pydeps.sh). A stamp of pydeps.txt makes a second run a no-op. When
# the packages cannot be had (no network, MAP_TRACKING_NO_PYDEPS=1) the build goes on without them and the
# detector's onnxruntime runtimes fall back to torch, saying so at start-up.
# Usage: tools/install_pydeps.sh [WS_DIR]
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"
req="$repo/tools/pydeps.txt"
dest="$ws/pydeps"
want="$(sha256sum < "$req" | cut -d' ' -f1)"
if [[ -f "$dest/.pydeps-sha256" && "$(cat "$dest/.pydeps-sha256")" == "$want" ]]; then
  echo "install_pydeps: $dest up to date"
  exit 0
fi
if [[ "${MAP_TRACKING_NO_PYDEPS:-}" == 1 ]]; then
  echo "install_pydeps: MAP_TRACKING_NO_PYDEPS=1: skipped (the detector's onnxruntime runtimes will fall back to torch)"
  exit 0
fi
mkdir -p "$ws"
tmp="$(mktemp -d "$ws/pydeps.tmp.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
start=$(date +%s)
pip=(/usr/bin/python3 -m pip install --quiet --disable-pip-version-check --no-deps --no-warn-script-location
     --target "$tmp" -r "$req")
log="$tmp.log"
if ! "${pip[@]}" > "$log" 2>&1; then
  # Debian's pip may refuse any install into an "externally managed" interpreter; --target writes only into
  # the private folder, so the override is safe here (and only here).
  if grep -q externally-managed "$log" && "${pip[@]}" --break-system-packages > "$log" 2>&1; then
    :
  else
    echo "install_pydeps: could not install $(grep -v '^\s*\(#\|$\)' "$req" | paste -sd' ') into $dest" >&2
    tail -5 "$log" >&2
    echo "install_pydeps: building without them: the detector's ~runtime onnxruntime falls back to torch" >&2
    rm -f "$log"
    exit 0
  fi
fi
rm -f "$log"
# The private folder must not bring its own numpy (it would shadow Debian's, which cv_bridge is built against).
if compgen -G "$tmp/numpy*" > /dev/null; then
  echo "install_pydeps: refusing: a numpy landed in the private folder" >&2
  exit 1
fi
echo "$want" > "$tmp/.pydeps-sha256"
rm -rf "$dest"
mv "$tmp" "$dest"
trap - EXIT
echo "install_pydeps: $(grep -v '^\s*\(#\|$\)' "$req" | paste -sd' ') -> $dest in $(( $(date +%s) - start )) s"
