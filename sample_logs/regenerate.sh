#!/bin/sh
# Regenerate the sample logs and their truth files in this folder, byte for byte.
# Usage: sh sample_logs/regenerate.sh   (uses the python on PATH, or $PYTHON)
set -e
cd "$(dirname "$0")"
exec "${PYTHON:-python}" -m fprlog.sim.samples .
