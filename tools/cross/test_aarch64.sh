#!/usr/bin/env bash
# make test-aarch64: the aarch64 build checked under qemu-user on this machine.
#   1. the gtests (ctest in build/aarch64: CMAKE_CROSSCOMPILING_EMULATOR runs each under qemu),
#      the ONNX parity fixtures written by the x86 onnxruntime-Python as for make test
#   2. hvio-run run on the demo sequence (make demo's: tank_survey, seed 0, short, scale 0.5),
#      by the x86_64 build and under qemu by the aarch64 build; trajectories compared
#      (tools/cross/compare_runs.py states the tolerance)
#   3. hvio-run model-info on the shipped detector and reliability models and on the test
#      fixture reliability net (contract checks)
# Timings go to build/aarch64/test-aarch64.json.
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
cd "$REPO_ROOT"
source tools/cross/qemu.sh
PY="$REPO_ROOT/.venv/bin/python"
NATIVE="$REPO_ROOT/build/runtime/hvio-run"
[[ -x "$NATIVE" ]] || { log "no x86_64 build/runtime/hvio-run: run make setup first"; exit 1; }
DEMO="$REPO_ROOT/build/cross-demo"
t0=$SECONDS
"$PY" -m export.fixtures "$BUILD/test_fixtures" >/dev/null
log "aarch64 gtests under qemu-user (ctest in build/aarch64)"
(cd "$BUILD" && ctest --output-on-failure --timeout 1200 -j "${HVIO_JOBS:-$(nproc)}") | tail -n 25 >&2
t_gtest=$((SECONDS - t0))
if [[ ! -f "$DEMO/sequence/.complete" ]]; then
  "$PY" -m hybrid_vio.cli.main simulate --scene tank_survey --seed 0 --short --scale 0.5 \
    --out "$DEMO/sequence" --overwrite >/dev/null
  touch "$DEMO/sequence/.complete"
fi
CONFIG="$REPO_ROOT/configs/runtime/tank_survey.yaml"
"$NATIVE" run --seq "$DEMO/sequence" --config "$CONFIG" --out "$DEMO/run-x86_64" --overwrite >/dev/null
t1=$SECONDS
log "hvio-run run on the demo sequence under qemu-user"
qemu_sysroot "$BUILD/hvio-run" run --seq "$DEMO/sequence" --config "$CONFIG" --out "$DEMO/run-aarch64" --overwrite >/dev/null
t_run=$((SECONDS - t1))
"$PY" tools/cross/compare_runs.py --seq "$DEMO/sequence" --x86 "$DEMO/run-x86_64/trajectory.tum" \
  --arm "$DEMO/run-aarch64/trajectory.tum" | tee "$DEMO/compare.json" >&2
for model in "$REPO_ROOT/models/detector/uodd_detector.onnx" "$REPO_ROOT/models/reliability/reliability.onnx" \
  "$BUILD/test_fixtures/reliability_net.onnx"; do
  qemu_sysroot "$BUILD/hvio-run" model-info --model "$model" >"$DEMO/model-info-$(basename "$model" .onnx).json"
  log "model-info under qemu: $(basename "$model") ok"
done
printf '{"gtest_s": %d, "demo_run_qemu_s": %d, "total_s": %d}\n' "$t_gtest" "$t_run" "$((SECONDS - t0))" \
  | tee "$BUILD/test-aarch64.json" >&2
