#!/usr/bin/env bash
# Sets everything up, then runs the main job headless.
set -eo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$HYLOS_ROOT"
hylos_run hylos_posture model_report "$@"
