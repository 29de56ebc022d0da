#!/usr/bin/env bash
# docs/figures/architecture.svg from docs/architecture.dot (Graphviz's dot).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
command -v dot > /dev/null || { echo "architecture.sh: Graphviz's dot is missing (Debian: apt-get install graphviz)" >&2; exit 1; }
dot -Tsvg "$root/docs/architecture.dot" -o "$root/docs/figures/architecture.svg.tmp"
mv "$root/docs/figures/architecture.svg.tmp" "$root/docs/figures/architecture.svg"
echo "docs/figures/architecture.svg written"
