#!/usr/bin/env bash
# End-to-end check of the real viewer binary under Xvfb: launch on the default scene, wait
# for the refined image, drag the camera with xdotool, and check that the screenshots are not
# blank and differ after the drag; select the object at the view's centre and drag its gizmo's
# x arrow, checking that it moved; then resize the window and check that the render's
# resolution followed (the viewer logs render sizes, gizmo arrows and moves with GLINT_LOG_UI).
# Screenshots go to $OUT_DIR (default target/e2e).
#
# Needs: xvfb xauth xdotool imagemagick libx11-xcb1 libxcursor1 libxi6 libxrandr2
#        libxkbcommon-x11-0 libegl1 libegl-mesa0 libgl1-mesa-dri mesa-vulkan-drivers
# Usage: scripts/e2e_xvfb.sh [path/to/glint]   (default: target/release/glint, built if absent)
set -euo pipefail

cd "$(dirname "$0")/.."
BIN=${1:-target/release/glint}
OUT_DIR=${OUT_DIR:-target/e2e}
REFINE_WAIT=${REFINE_WAIT:-25}
mkdir -p "$OUT_DIR"
[ -x "$BIN" ] || cargo build --release

DISPLAY_NUM=${DISPLAY_NUM:-99}
export DISPLAY=":$DISPLAY_NUM"
Xvfb "$DISPLAY" -screen 0 1280x800x24 -nolisten tcp >"$OUT_DIR/xvfb.log" 2>&1 &
XVFB_PID=$!
APP_PID=""
cleanup() {
    [ -n "$APP_PID" ] && kill "$APP_PID" 2>/dev/null || true
    kill "$XVFB_PID" 2>/dev/null || true
}
trap cleanup EXIT
for _ in $(seq 50); do xdpyinfo >/dev/null 2>&1 && break; sleep 0.1; done 2>/dev/null || sleep 1

# Software rendering; no recovery file from this run.
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan,gl}
export LIBGL_ALWAYS_SOFTWARE=1
export GLINT_NO_RECOVERY=1
export GLINT_LOG_UI=1
export WINIT_UNIX_BACKEND=x11
unset WAYLAND_DISPLAY
"$BIN" scenes/default.toml >"$OUT_DIR/glint.log" 2>&1 &
APP_PID=$!

# Wait for the window.
WIN=""
for _ in $(seq 100); do
    WIN=$(xdotool search --name "Glint" 2>/dev/null | head -n1 || true)
    [ -n "$WIN" ] && break
    kill -0 "$APP_PID" 2>/dev/null || { echo "glint exited early:"; cat "$OUT_DIR/glint.log"; exit 1; }
    sleep 0.2
done
[ -n "$WIN" ] || { echo "no Glint window appeared"; cat "$OUT_DIR/glint.log"; exit 1; }
xdotool windowsize "$WIN" 1280 800 windowmove "$WIN" 0 0 || true

# Let the image refine (16 spp of 640x480 on a couple of cores), then capture.
sleep "$REFINE_WAIT"
import -window root "$OUT_DIR/before.png"

# Orbit: left-drag across the viewport (the image sits right of the 330-px inspector).
xdotool mousemove 820 420 mousedown 1
for i in $(seq 1 20); do xdotool mousemove $((820 + i * 8)) $((420 + i * 2)); sleep 0.03; done
import -window root "$OUT_DIR/during.png"
xdotool mouseup 1
sleep "$REFINE_WAIT"
import -window root "$OUT_DIR/after.png"
kill -0 "$APP_PID" 2>/dev/null || { echo "glint died during the drag"; cat "$OUT_DIR/glint.log"; exit 1; }

# Not blank: many distinct colours. Changed: a large fraction of pixels differ.
colours() { convert "$1" -format %k info:; }
for f in before after; do
    n=$(colours "$OUT_DIR/$f.png")
    echo "$f.png: $n distinct colours"
    [ "$n" -gt 1000 ] || { echo "FAIL: $f.png looks blank"; exit 1; }
done
changed=$(compare -metric AE -fuzz 2% "$OUT_DIR/before.png" "$OUT_DIR/after.png" null: 2>&1 || true)
changed=${changed%% *}
echo "pixels changed by the drag: $changed"
[ "${changed%.*}" -gt 20000 ] || { echo "FAIL: the drag did not change the image"; exit 1; }
# Gizmo: click the object at the view's centre to select it, then drag its x arrow (the
# viewer logs where the arrows are drawn) 100 px along itself; the object must move.
xdotool mousemove 678 435 click 1
arrow=""
for _ in $(seq 50); do
    arrow=$(grep -o 'gizmo x arrow [-0-9]*,[-0-9]* -> [-0-9]*,[-0-9]*' "$OUT_DIR/glint.log" | tail -n1 || true)
    [ -n "$arrow" ] && break
    sleep 0.2
done
[ -n "$arrow" ] || { echo "FAIL: clicking the view's centre selected nothing with a gizmo"; cat "$OUT_DIR/glint.log"; exit 1; }
read -r sx sy ex ey < <(echo "$arrow" | sed 's/gizmo x arrow //; s/ -> /,/' | tr ',' ' ')
read -r mx my ux uy < <(awk -v a="$sx" -v b="$sy" -v c="$ex" -v d="$ey" 'BEGIN {
    l = sqrt((c - a) ^ 2 + (d - b) ^ 2); if (l == 0) l = 1;
    printf "%d %d %f %f\n", (a + c) / 2, (b + d) / 2, (c - a) / l, (d - b) / l }')
echo "gizmo x arrow: $arrow; dragging from $mx,$my"
sleep 2
import -window root "$OUT_DIR/gizmo_before.png"
xdotool mousemove "$mx" "$my" mousedown 1
for i in $(seq 1 20); do
    xdotool mousemove "$(awk -v m="$mx" -v u="$ux" -v k="$i" 'BEGIN { printf "%d", m + u * 5 * k }')" \
        "$(awk -v m="$my" -v u="$uy" -v k="$i" 'BEGIN { printf "%d", m + u * 5 * k }')"
    sleep 0.03
done
xdotool mouseup 1
sleep 1
moved=$(grep -o 'gizmo moved .*' "$OUT_DIR/glint.log" | tail -n1 || true)
echo "${moved:-nothing moved}"
[ -n "$moved" ] || { echo "FAIL: the gizmo drag moved nothing"; exit 1; }
sleep "$((REFINE_WAIT / 2))"
import -window root "$OUT_DIR/gizmo_after.png"
changed=$(compare -metric AE -fuzz 2% "$OUT_DIR/gizmo_before.png" "$OUT_DIR/gizmo_after.png" null: 2>&1 || true)
changed=${changed%% *}
echo "pixels changed by the gizmo drag: $changed"
[ "${changed%.*}" -gt 2000 ] || { echo "FAIL: the gizmo drag did not change the image"; exit 1; }
# A bare X server has no desktop portal: Ctrl+O opens Glint's own file picker (logged), which
# Escape closes again.
xdotool windowfocus --sync "$WIN" 2>/dev/null || true
xdotool key ctrl+o
picker=""
for _ in $(seq 25); do
    picker=$(grep -o 'file picker .*' "$OUT_DIR/glint.log" | tail -n1 || true)
    [ -n "$picker" ] && break
    sleep 0.2
done
echo "${picker:-no file picker}"
[ -n "$picker" ] || { echo "FAIL: Ctrl+O opened no file picker"; cat "$OUT_DIR/glint.log"; exit 1; }
sleep 1
import -window root "$OUT_DIR/picker.png"
xdotool key Escape
sleep 1
# Resize: the render's resolution follows the viewport (the last logged size shrinks).
last_size() { grep -o 'viewport render [0-9]*x[0-9]*' "$OUT_DIR/glint.log" | tail -n1 | grep -o '[0-9]*x[0-9]*'; }
big=$(last_size)
[ -n "$big" ] || { echo "FAIL: no viewport render size logged"; cat "$OUT_DIR/glint.log"; exit 1; }
xdotool windowsize "$WIN" 1000 640 || true
small=""
for _ in $(seq 50); do
    small=$(last_size)
    [ "$small" != "$big" ] && break
    sleep 0.2
done
echo "viewport render: $big before the resize, $small after"
[ "${small%x*}" -lt "${big%x*}" ] && [ "${small#*x}" -lt "${big#*x}" ] \
    || { echo "FAIL: the render's resolution did not follow the window"; exit 1; }
sleep 3
import -window root "$OUT_DIR/resized.png"
kill -0 "$APP_PID" 2>/dev/null || { echo "glint died after the resize"; cat "$OUT_DIR/glint.log"; exit 1; }
echo "e2e OK: screenshots in $OUT_DIR"
