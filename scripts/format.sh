#!/usr/bin/env bash
# Formats mocap's C++ with clang-format (.clang-format), or with --check reports every file
# that differs and fails; the `format` CTest entry runs the check.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
tool="${CLANG_FORMAT:-clang-format}"
command -v "$tool" > /dev/null || { echo "format.sh: $tool is missing (Debian: apt-get install clang-format)" >&2; exit 1; }
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cpp' '*.h' 2> /dev/null | grep -v '^tests/fuzz/regressions/' ||
                     find core likelihood carve pipeline plugins tools tests -name '*.cpp' -o -name '*.h')
if [ "${1:-}" = "--check" ]; then
  "$tool" --dry-run -Werror "${files[@]}"
  echo "format.sh: ${#files[@]} files follow .clang-format"
else
  "$tool" -i "${files[@]}"
fi
