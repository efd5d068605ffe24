#!/usr/bin/env bash
# The project's test command (README, .ci/run): installs what the tests need, then runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
# Python packages used by the external-client tests (zenoh subscriber, MCAP reader), if any.
if [ -f tests/requirements.txt ]; then
  python3 -m pip install --quiet --disable-pip-version-check -r tests/requirements.txt
fi
# The browser test of the teaching page (tests/tests/teach_web.rs): Debian's Chromium, and
# playwright-core from the npm registry at the version tests/web/package-lock.json pins.
if ! [ -x /usr/bin/chromium ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q chromium >/dev/null 2>&1 \
    || { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; }
fi
if ! [ -d tests/web/node_modules/playwright-core ]; then
  (cd tests/web && npm ci --no-audit --no-fund --loglevel=error)
fi
export HEXSKIN_BROWSER_TESTS=require
cargo test --workspace "$@"
