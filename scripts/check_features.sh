#!/usr/bin/env bash
# Checks that the extension's build (bimanual_native, what maturin compiles) and the Rust tests
# (`cargo test -p env_core`, with its dev-dependencies) resolve every shared crate with the same
# features, so the tests reuse the extension's compiled crates instead of building them again.
# When this fails after a dependency change, add the crates it lists, with the features shown,
# to workspace_hack/Cargo.toml.
set -euo pipefail
cd "$(dirname "$0")/.."
tree() {
  cargo tree --offline -p "$1" -e "$2" --prefix none --format "{p}|{f}" 2>/dev/null \
    | sed 's/ (\*)//; s/ (proc-macro)//; s| (/[^)]*)||' | sort -u
}
diff=$(join -t'|' <(tree bimanual_native normal,build) <(tree env_core normal,build,dev) | awk -F'|' '$2 != $3')
if [ -n "$diff" ]; then
  echo "error: these crates get other features in the extension's build than in cargo test -p env_core" >&2
  echo "(crate|features for bimanual_native|features for env_core's tests); list them in workspace_hack/Cargo.toml:" >&2
  echo "$diff" >&2
  exit 1
fi
echo "dependency features: the extension and the Rust tests share every compiled crate"
