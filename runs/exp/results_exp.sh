#!/usr/bin/env bash
# The session queues' copy of scripts/results.sh before it took EXTRA and WORK; now the script itself.
exec bash "$(dirname "$0")/../../scripts/results.sh" "$@"
