# shellcheck shell=bash
# The revision a results page records, for every script that writes one (scripts/reproduce.sh,
# bench.sh, distance_latency.sh, radius_fit.sh, service_latency.sh, soak.sh). Source it from the
# repository root:  . scripts/lib/revision.sh

# source_revision [--short]: HEAD's hash (abbreviated with --short), with "-dirty" when the tree
# differs from HEAD in anything but Markdown and docs/figures (the pages and figures these scripts
# write); "unknown" outside a git checkout.
source_revision() {
  local rev
  rev=$(git rev-parse "$@" HEAD 2>/dev/null || echo unknown)
  git diff --quiet HEAD -- . ':!*.md' ':!docs/figures' 2>/dev/null || rev="$rev-dirty"
  echo "$rev"
}
