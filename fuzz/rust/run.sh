#!/usr/bin/env bash
# Coverage-guided fuzzing of the engine's weights, scene and utterance parsers with AFL++
# (cargo-afl).
#   bash fuzz/rust/run.sh -E 1000000     # one million executions per target
#   bash fuzz/rust/run.sh -V 20          # 20 seconds per target (CI)
#   TARGETS=text bash fuzz/rust/run.sh -E 1000000   # one target
# Fails when a target crashes or hangs; the findings stay in $OUT (default target/afl).
set -euo pipefail
cd "$(dirname "$0")"
OUT=${OUT:-target/afl}
command -v cargo-afl >/dev/null || cargo install --locked cargo-afl
cargo afl build --release --quiet
export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1 AFL_NO_AFFINITY=1
status=0
mkdir -p "$OUT"
for target in ${TARGETS:-weights scene text}; do
  rm -rf "$OUT/$target"
  cargo afl fuzz -i "seeds/$target" -o "$OUT/$target" "$@" "target/release/$target" \
    > "$OUT.$target.log" 2>&1 || true
  stats="$OUT/$target/default/fuzzer_stats"
  [ -f "$stats" ] || { echo "fuzz $target: no statistics (see $OUT.$target.log)"; status=1; continue; }
  execs=$(awk -F': ' '/^execs_done/ {print $2}' "$stats")
  rate=$(awk -F': ' '/^execs_per_sec/ {print $2}' "$stats")
  crashes=$(awk -F': ' '/^saved_crashes/ {print $2}' "$stats")
  hangs=$(awk -F': ' '/^saved_hangs/ {print $2}' "$stats")
  cover=$(awk -F': ' '/^bitmap_cvg/ {print $2}' "$stats")
  echo "fuzz $target: $execs executions ($rate/s), edge coverage $cover, $crashes crashes, $hangs hangs"
  if [ "$crashes" != "0" ] || [ "$hangs" != "0" ]; then status=1; fi
done
exit $status
