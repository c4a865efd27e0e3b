#!/usr/bin/env bash
# The viewer's figures and size table: replays collide_s5.csv into a view page (paper and exact),
# exports trajectory 63 of the paper suite (data/experiments/paper.ini, the late stop of the paper
# solver in docs/claims.md) and replays it with exact and paper under the suite's watchdog
# settings, runs the evaluate of docs/results/evaluate_speed03.md with exact and paper (paper
# criterion, previous policy) with --html, and screenshots the pages in headless Chromium:
#   docs/figures/view_collide_s5.png, docs/figures/view_trajectory63.png,
#   docs/figures/view_evaluate_index.png, docs/results/viewer_size.md (page sizes, measured here,
#   and the summaries of the trajectory-63 replay).
# Needs a Release build (bash scripts/setup.sh), chromium and libjs-three (scripts/deps.sh).
# About a minute on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CAPWATCH:-build/cli/capwatch}
OUT=${CAPWATCH_RESULTS:-build/results}/views
FIG=docs/figures
CELL=data/cells/two_irb120.ini
[ -x "$BIN" ] || { echo "screenshots: $BIN missing (run bash scripts/setup.sh)" >&2; exit 2; }
command -v chromium >/dev/null || { echo "screenshots: chromium missing (scripts/deps.sh)" >&2; exit 2; }
rm -rf "$OUT"
mkdir -p "$OUT"

# shoot PAGE URL-SUFFIX PNG [WIDTHxHEIGHT]
shoot() {
  local size=${4:-1280,800}
  chromium --headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader \
    --hide-scrollbars --window-size="$size" --virtual-time-budget=2000 \
    --user-data-dir="$OUT/profile" --screenshot="$3" "file://$(realpath "$1")$2" >/dev/null 2>&1
  echo "wrote $3" >&2
}

collide_cmd="$BIN replay --cell $CELL --trajectory data/trajectories/collide_s5.csv --compare paper,exact --html $OUT/collide_s5.html"
$collide_cmd >/dev/null
single_cmd="$BIN replay --cell $CELL --trajectory data/trajectories/collide_s5.csv --backend paper --html $OUT/collide_s5_paper.html"
$single_cmd >/dev/null
shoot "$OUT/collide_s5.html" "?t=first_stop&plot=1" "$FIG/view_collide_s5.png" 1280,900

# Trajectory 63 of the paper suite, from the experiment's own seed stream (capwatch trajectory
# --experiment), replayed with the settings of the suite's watchdog: the paper criterion, the
# previous skip policy and the config's t_r, kappa limit and S, read from the config (its cell.file
# is $CELL). The page opens on the paper run (run 1) at its first stop, wide enough for the lead
# time labels of the first half second.
PAPER=data/experiments/paper.ini
key() {
  local v
  v=$(sed -n "s/^$1 *= *//p" "$PAPER")
  [ -n "$v" ] || { echo "screenshots: no $1 in $PAPER" >&2; exit 2; }
  echo "$v"
}
t63_cmd="$BIN trajectory --experiment $PAPER --index 63 --out $OUT/paper_t63.csv"
$t63_cmd >/dev/null
t63_view_cmd="$BIN replay --cell $CELL --trajectory $OUT/paper_t63.csv --compare exact,paper --criterion paper --skip-policy previous --response-time $(key response_time_s) --kappa-max $(key kappa_max) --safety $(key safety_m) --html $OUT/paper_t63.html"
$t63_view_cmd > "$OUT/paper_t63.json"
shoot "$OUT/paper_t63.html" "?run=1&t=first_stop&plot=1" "$FIG/view_trajectory63.png" 1600,900

eval_cmd="$BIN evaluate --cell $CELL --trajectories 100 --seed 1 --duration 10 --threads 2 --speed-scale 0.3 --backends exact,paper --criteria paper --skip-policies previous --html $OUT/evaluate_speed03"
$eval_cmd >/dev/null 2>&1
shoot "$OUT/evaluate_speed03/index.html" "" "$FIG/view_evaluate_index.png" 1100,700

# A ten-second two-robot replay: the trajectory of evaluate's trajectory 63 (seed 64), one backend
# and two.
traj_cmd="$BIN trajectory --cell $CELL --seed 64 --duration 10 --speed-scale 0.3 --out $OUT/seed64.csv"
$traj_cmd >/dev/null
one_cmd="$BIN replay --cell $CELL --trajectory $OUT/seed64.csv --backend exact --html $OUT/seed64_exact.html"
$one_cmd >/dev/null
two_cmd="$BIN replay --cell $CELL --trajectory $OUT/seed64.csv --compare exact,paper --html $OUT/seed64_compare.html"
$two_cmd >/dev/null
three=$(stat -L -c %s /usr/share/javascript/three/build/three.min.js)
# The binary's own revision, as the pages record it.
rev=$(grep -o '"revision":"[^"]*"' "$OUT/seed64_exact.html" | head -1 | cut -d'"' -f4)
bytes() { stat -L -c %s "$1"; }
cycles() { grep -o '"cycles":[0-9]*' "$1" | head -1 | cut -d: -f2; }
# The body, written with its head by the one page writer.
{
  echo "Every page inlines three.js ($three bytes of three.min.js) and its license."
  echo
  echo "| page | cycles | runs | bytes | MB |"
  echo "|---|---|---|---|---|"
  for row in "seed64_exact.html|1" "seed64_compare.html|2" "collide_s5_paper.html|1" "collide_s5.html|2" \
             "paper_t63.html|2" "evaluate_speed03/trajectory_063.html|2"; do
    f=${row%|*}; runs=${row#*|}
    b=$(bytes "$OUT/$f")
    printf '| %s | %s | %s | %s | %s |\n' "$f" "$(cycles "$OUT/$f")" "$runs" "$b" \
      "$(awk -v b="$b" 'BEGIN { printf "%.2f", b / 1e6 }')"
  done
  total=$(du -sb "$OUT/evaluate_speed03" | cut -f1)
  printf '\nThe evaluate folder (index.html and 100 pages): %s bytes.\n' "$total"
  # The replay's summary lines, one per backend: what the trajectory-63 figure shows.
  printf '\n## Trajectory 63 of paper.ini\n\n'
  printf 'The summaries of the replay of paper_t63.html (`replay --compare exact,paper`, paper criterion, previous policy; times in s).\n\n'
  echo "| backend | first stop | first contact | lead time | outcome | first stop pair |"
  echo "|---|---|---|---|---|---|"
  field() { grep -o "\"$2\":[^,}]*" <<<"$1" | head -1 | cut -d: -f2- | tr -d '"'; }
  while IFS= read -r line; do
    printf '| %s | %s | %s | %s | %s | %s |\n' "$(field "$line" backend)" \
      "$(field "$line" first_stop_t)" "$(field "$line" first_contact_t)" \
      "$(field "$line" lead_time)" "$(field "$line" outcome)" "$(field "$line" first_stop_pair)"
  done < "$OUT/paper_t63.json"
} | /usr/bin/python3 scripts/lib/results_page.py docs/results/viewer_size.md \
  --title "Size of the view pages" --regenerated-by "bash scripts/screenshots.sh" --revision "$rev" \
  --command "$(printf '%s\n' "$traj_cmd" "$one_cmd" "$two_cmd" "$single_cmd" "$t63_cmd" \
                          "$t63_view_cmd" "$eval_cmd")"
echo "wrote docs/results/viewer_size.md" >&2
