#!/usr/bin/env bash
# Configures and builds the toolkit (Release) into ./build. Used by the two README commands.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
# `import fizzy` for Debian's /usr/bin/python3 in any new shell: a .pth file in its site
# folder naming this build's package folder (docs/python.md). The last build set up wins.
if [ -d build/python/fizzy ]; then
  site="$(/usr/bin/python3 -c 'import site; print(site.getsitepackages()[0])')"
  if mkdir -p "$site" 2>/dev/null && printf '%s\n' "$PWD/build/python" > "$site/fizzy.pth" 2>/dev/null; then
    echo "build: /usr/bin/python3 imports fizzy from $PWD/build/python ($site/fizzy.pth)"
  else
    echo "build: could not write $site/fizzy.pth; use PYTHONPATH=$PWD/build/python" >&2
  fi
fi
