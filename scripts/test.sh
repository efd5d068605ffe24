#!/usr/bin/env bash
# The project's test command (README, .ci/run): installs what the tests need, then runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
# Python packages used by the external-client tests (zenoh subscriber, MCAP reader), if any.
if [ -f tests/requirements.txt ]; then
  python3 -m pip install --quiet --disable-pip-version-check -r tests/requirements.txt
fi
cargo test --workspace "$@"
