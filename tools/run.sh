#!/usr/bin/env bash
# Run a command inside the auv-fleet environment (venv or system ROS 2 + install/).
set -eo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
exec "$@"
