#!/usr/bin/env bash
# CycloneDDS 0.10.2 for the Go2 bridge (the version the Go2 speaks):
#   1. Debian's cyclonedds-dev (0.10.2 on bookworm) if it is missing;
#   2. PyPI cyclonedds==0.10.2 built from source against it, into the venv given as $1
#      (default: <repo>/.venv). Its build wants CYCLONEDDS_HOME with include/, lib/ and bin/ under
#      one prefix; Debian splits them (/usr/include, /usr/lib/<multiarch>, /usr/bin), so a prefix of
#      symlinks is made at <venv>/opt/cyclonedds-debian (the built module loads libddsc through it).
# Idempotent: when the venv already imports cyclonedds 0.10.2 it only says so (about a second).
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${1:-$REPO/.venv}"
PY="$VENV/bin/python"
VERSION="0.10.2"
PREFIX="$VENV/opt/cyclonedds-debian"

if [ ! -x "$PY" ]; then
    echo "setup_cyclonedds: no Python at $PY (make the venv first)" >&2
    exit 1
fi

check() {
    "$PY" - "$VERSION" <<'PYEOF' 2>/dev/null
import sys, importlib.metadata as md
assert md.version("cyclonedds") == sys.argv[1]
import cyclonedds.__library__ as lib, os
assert os.path.exists(lib.library_path)
from cyclonedds.domain import DomainParticipant  # loads libddsc
PYEOF
}

if check; then
    echo "setup_cyclonedds: cyclonedds $VERSION already in $VENV"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

if ! dpkg-query -W -f='${Status}' cyclonedds-dev 2>/dev/null | grep -q "install ok installed"; then
    candidate="$(apt-cache policy cyclonedds-dev 2>/dev/null | awk '/Candidate:/ {print $2}')"
    if [ -z "$candidate" ] || [ "$candidate" = "(none)" ]; then
        echo "setup_cyclonedds: no cyclonedds-dev candidate; running apt-get update"
        $SUDO apt-get update -qq
        candidate="$(apt-cache policy cyclonedds-dev 2>/dev/null | awk '/Candidate:/ {print $2}')"
    fi
    case "$candidate" in
        0.10.*) ;;
        *) echo "setup_cyclonedds: apt offers cyclonedds-dev '$candidate', need 0.10.x (Debian bookworm has 0.10.2)" >&2
           exit 1 ;;
    esac
    echo "setup_cyclonedds: installing cyclonedds-dev $candidate"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq cyclonedds-dev >/dev/null
fi

LIBDDSC="$(dpkg-query -L cyclonedds-dev | grep '/libddsc\.so$' | head -n1)"
if [ -z "$LIBDDSC" ] || [ ! -e "$LIBDDSC" ]; then
    echo "setup_cyclonedds: cyclonedds-dev is installed but libddsc.so was not found in it" >&2
    exit 1
fi
LIBDIR="$(dirname "$LIBDDSC")"
mkdir -p "$PREFIX"
ln -sfn /usr/include "$PREFIX/include"
ln -sfn "$LIBDIR" "$PREFIX/lib"
ln -sfn /usr/bin "$PREFIX/bin"

echo "setup_cyclonedds: building PyPI cyclonedds==$VERSION against $PREFIX"
CYCLONEDDS_HOME="$PREFIX" "$PY" -m pip install -q --no-binary cyclonedds "cyclonedds==$VERSION"

if ! check; then
    echo "setup_cyclonedds: cyclonedds $VERSION was installed but does not import from $VENV" >&2
    "$PY" -c "import cyclonedds.domain" || true
    exit 1
fi
echo "setup_cyclonedds: cyclonedds $VERSION ready in $VENV"
