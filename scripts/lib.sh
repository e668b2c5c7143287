# Sourced first by the scripts here, with the script's own arguments: sets -euo pipefail, ROOT
# (the checkout) and BIN (the tools of BUILD_DIR: the script's first argument, ROOT/build when it is
# absent or empty).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${1:-$ROOT/build}/bin"
