"""Exit 0 if the dashboard's liveness endpoint answers 200, else 1: the image's HEALTHCHECK (slim has no curl).

Reads SLOSH_PORT and SLOSH_ADDRESS like the entry point. The endpoint is Panel's `--liveness`, which
answers without a login, so the check also works with basic auth or OAuth on.
"""

import os
import sys
import urllib.request

port = os.environ.get("SLOSH_PORT", "5006")
address = os.environ.get("SLOSH_ADDRESS", "0.0.0.0")
host = "127.0.0.1" if address in ("", "0.0.0.0", "::", "*") else address
try:
    with urllib.request.urlopen(f"http://{host}:{port}/liveness", timeout=4) as response:
        sys.exit(0 if response.status == 200 else 1)
except OSError as error:
    print(f"healthcheck: http://{host}:{port}/liveness: {error}", file=sys.stderr)
    sys.exit(1)
