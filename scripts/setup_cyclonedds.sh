#!/usr/bin/env bash
# CycloneDDS 0.10.2 for the Go2 bridge (the version the Go2 speaks):
#   1. Debian's cyclonedds-dev and cyclonedds-tools (idlc) (0.10.2 on bookworm) if missing;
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

installed() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

# cyclonedds-tools brings idlc, which the C interoperability test uses.
if installed cyclonedds-dev && installed cyclonedds-tools && check; then
    echo "setup_cyclonedds: cyclonedds $VERSION already in $VENV"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

if ! installed cyclonedds-dev || ! installed cyclonedds-tools; then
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
    echo "setup_cyclonedds: installing cyclonedds-dev and cyclonedds-tools $candidate"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq cyclonedds-dev cyclonedds-tools >/dev/null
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
# Its own dependencies, pinned like requirements.lock.
CYCLONEDDS_HOME="$PREFIX" "$PY" -m pip install -q --disable-pip-version-check --no-binary cyclonedds \
    "cyclonedds==$VERSION" rich-click==1.9.9 click==8.5.1 rich==15.0.0 markdown-it-py==4.3.0 mdurl==0.1.2

if ! check; then
    echo "setup_cyclonedds: cyclonedds $VERSION was installed but does not import from $VENV" >&2
    "$PY" -c "import cyclonedds.domain" || true
    exit 1
fi
echo "setup_cyclonedds: cyclonedds $VERSION ready in $VENV"
