#!/usr/bin/env bash
# System libraries for the renderers, installed with apt when we are root:
#   libllvm19  - Mitsuba's fast llvm_ad_rgb variant (LLVM 15 crashes it)
#   libosmesa6 / libegl1 - MuJoCo's offscreen renderer (preview and keyframe images)
# Without root (or without apt) we fall back cleanly: Mitsuba uses scalar_rgb and
# MuJoCo previews are skipped; nothing else depends on these libraries.
set -u
stamp=".venv/.system-deps"
[ -f "$stamp" ] && exit 0
pkgs="libllvm19 libosmesa6 libegl1"
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  if dpkg -s $pkgs >/dev/null 2>&1; then
    echo "setup: system libraries present ($pkgs)"
  else
    echo "setup: installing $pkgs with apt-get"
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs; } >/tmp/transgrasp-apt.log 2>&1; then
      echo "setup: WARNING apt-get failed (see /tmp/transgrasp-apt.log); Mitsuba falls back to scalar_rgb, MuJoCo previews are off"
      exit 0
    fi
  fi
else
  echo "setup: not root or no apt-get: skipping $pkgs; Mitsuba falls back to scalar_rgb (slower), MuJoCo previews are off"
  exit 0
fi
mkdir -p .venv && touch "$stamp"
