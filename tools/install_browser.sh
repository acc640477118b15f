#!/usr/bin/env bash
# The console's browser tests need Debian's chromium and chromium-driver (no browser download at run
# time). Installs them when they are missing and this runs as root; otherwise says what to install.
set -euo pipefail
if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing chromium and chromium-driver for the console's browser tests" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
else
  echo "note: the console's browser tests need chromium and chromium-driver: apt-get install -y chromium chromium-driver" >&2
fi
