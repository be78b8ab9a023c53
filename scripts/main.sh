#!/usr/bin/env bash
# Sets everything up, then runs the main job headless: the paper's asymmetric-terrain
# experiment (sec. 4.5, Figs. 15-16) with posture control (`asymmetric`) and in pure
# rolling mode (`asymmetric_rolling`), each with the bridge and the four nodes in their
# own processes, then prints the comparison table against the paper. Each run also writes
# its video (--video: video.mp4, video.gif, still.png) and the two stills go side by side
# into $RESULTS/asymmetric_stills.png. Extra arguments go to both runs (e.g. --speed
# 0.25). Results: $HYLOS_RESULTS (default ./results).
set -eo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$HYLOS_ROOT"
RESULTS=${HYLOS_RESULTS:-$HYLOS_ROOT/results}
for scenario in asymmetric asymmetric_rolling; do
  echo "[main] run_scenario $scenario"
  hylos_run hylos_bringup run_scenario "$scenario" --video --output "$RESULTS" "$@"
done
echo
hylos_run hylos_bringup compare "$RESULTS/asymmetric" "$RESULTS/asymmetric_rolling" \
  --stills "$RESULTS/asymmetric_stills.png"
