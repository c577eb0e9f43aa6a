#!/usr/bin/env python3
"""docs/openapi.yaml parses as OpenAPI 3 and lists exactly the routes server/routes.cpp registers."""
import re
import sys
from pathlib import Path

import yaml

root = Path(sys.argv[1])
spec = yaml.safe_load((root / "docs/openapi.yaml").read_text())
assert spec["openapi"].startswith("3."), spec["openapi"]
# Path parameters compare by position, not name: the server's patterns do not name them.
def shape(path):
    return re.sub(r"\{[^}]+\}", "{}", path)


documented = {(method.upper(), shape(path)) for path, item in spec["paths"].items()
              for method in item if method in ("get", "post", "delete", "put", "patch")}

source = (root / "server/routes.cpp").read_text()
registered = set()
for method, pattern in re.findall(r'server\.(Get|Post|Delete|Put)\(R?"(?:\()?([^"]+?)(?:\))?"', source):
    path = pattern.replace("([^/]+)", "{}")
    registered.add((method.upper(), path))

missing, extra = registered - documented, documented - registered
for method, path in sorted(missing):
    print(f"FAILED: {method} {path} is served but not in docs/openapi.yaml")
for method, path in sorted(extra):
    print(f"FAILED: {method} {path} is in docs/openapi.yaml but not served")
for item in spec["paths"].values():
    for op in item.values():
        if isinstance(op, dict) and "responses" in op:
            for ref in re.findall(r"'\$ref': '#/components/(\w+)/(\w+)'", str(op)):
                assert ref[1] in spec["components"][ref[0]], ref
print(f"{len(registered & documented)} passed, {len(missing) + len(extra)} failed")
sys.exit(1 if missing or extra else 0)
