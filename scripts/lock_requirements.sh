#!/usr/bin/env bash
# Resolve requirements.in to the exact set of PyPI distributions (requirements.lock).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
report=$(mktemp)
.venv/bin/python -m pip install -q --disable-pip-version-check --dry-run --ignore-installed \
  --report "$report" -r requirements.in
{
  echo "# Exact pins of every Python package df-stack installs into .venv (scripts/setup.sh),"
  echo "# resolved from requirements.in by scripts/lock_requirements.sh. Do not edit by hand."
  .venv/bin/python - "$report" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
for name, ver in sorted((i["metadata"]["name"].lower(), i["metadata"]["version"]) for i in r["install"]):
    print(f"{name}=={ver}")
PY
} > requirements.lock
rm -f "$report"
echo "requirements.lock: $(grep -vc '^#' requirements.lock) packages"
