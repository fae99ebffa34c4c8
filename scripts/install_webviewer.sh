#!/usr/bin/env bash
# Install what test/test_webviewer.py and scripts/webviewer/ need, each only when missing:
#  - Debian's chromium (apt-get, as root), for headless screenshots;
#  - from npm, pinned, into .webviewer/ (or $MILLBOT_WEBVIEWER_DIR): @foxglove/studio-base 1.48.0, whose
#    assets/ is Foxglove Studio's prebuilt web bundle (npm has no Lichtblick web build: @lichtblick/suite is the
#    extension API's typings only), and React 17.0.2, the version that bundle was built against.
# Not part of `make deps`: about 200 MB of npm packages and 370 MB of Debian packages.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DIR="${MILLBOT_WEBVIEWER_DIR:-$ROOT/.webviewer}"
NPM_PACKAGES=("@foxglove/studio-base@1.48.0" "react@17.0.2" "react-dom@17.0.2")
APT_PACKAGES=(chromium)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  [ "$(id -u)" = 0 ] || { echo "error: ${missing[*]} missing; run as root or: sudo apt-get install ${missing[*]}"; exit 1; }
  echo "installing ${missing[*]} (apt-get)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" > /dev/null
fi

installed() {  # name@version present in $DIR/node_modules?
  local name="${1%@*}" version="${1##*@}"
  [ -f "$DIR/node_modules/$name/package.json" ] &&
    [ "$(node -p "require('$DIR/node_modules/$name/package.json').version")" = "$version" ]
}
need=()
for p in "${NPM_PACKAGES[@]}"; do installed "$p" || need+=("$p"); done
if [ ${#need[@]} -gt 0 ]; then
  command -v npm > /dev/null || { echo "error: npm not found (Debian: apt-get install npm)"; exit 1; }
  echo "installing ${NPM_PACKAGES[*]} (npm) into $DIR"
  mkdir -p "$DIR"
  [ -f "$DIR/package.json" ] || echo '{"name": "millbot-webviewer", "private": true}' > "$DIR/package.json"
  npm install --prefix "$DIR" --save-exact --ignore-scripts --no-audit --no-fund --loglevel=error "${NPM_PACKAGES[@]}"
fi
test -f "$DIR/node_modules/@foxglove/studio-base/assets/index.js"
echo "web viewer: $DIR ($(du -sh "$DIR" | cut -f1)); $(chromium --version 2>/dev/null)"
