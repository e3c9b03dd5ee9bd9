#!/usr/bin/env bash
# The GPU check, on one machine with an NVIDIA GPU (an H100 here), in well under 10 minutes, with
# nothing from the network: the wheels come from benchmarks/device_wheels.sh (.whl-part-*/, carried).
#   bash benchmarks/device_check.sh             # writes under $OUT (default benchmarks/results/device)
# 1. the CUDA tests (tests/test_cuda.py) and the backend parity tests on the GPU machine's CPU;
# 2. benchmarks/device_throughput.py: env frames/s of rigid-sliding, rigid-insertion, rope-closing
#    and cloth-hanging at 1000 and 4096 envs on both backends, the training loop at 1000 envs at the
#    paper's config (on MuJoCo Warp; the rigid tasks also on MuJoCo's C engine on the machine's
#    cores) and HEPi forward+backward at the paper's config;
# each step's output in $OUT, and nvidia-smi's view of the card.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-benchmarks/results/device}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 MUJOCO_GL=egl
if compgen -G ".whl-part-*/wheels.tar.*" > /dev/null; then
  rm -rf /tmp/wheels /tmp/site
  cat $(ls -v .whl-part-*/wheels.tar.*) | tar -C /tmp -xf - || exit 1
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target /tmp/site \
    /tmp/wheels/*.whl || exit 1
  export PYTHONPATH=/tmp/site
fi
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.csv"
python3 -c "import torch, mujoco; print('torch', torch.__version__, 'mujoco', mujoco.__version__)" | tee "$OUT/versions.txt"
python3 -c "import warp, mujoco_warp; print('warp', warp.__version__)" 2>&1 | tee -a "$OUT/versions.txt"
timeout 240 python3 -m pytest -q -p no:cacheprovider tests/test_cuda.py tests/test_physics_backend.py \
  2>&1 | tee "$OUT/tests.log"
for group in rigid deformable; do
  if [[ $group == rigid ]]; then tasks="rigid-sliding rigid-insertion"; train="mujoco mujoco-warp"
  else tasks="rope-closing cloth-hanging"; train="mujoco-warp"; fi  # deformables: MuJoCo's C engine too slow at 1000 envs
  timeout 200 python3 benchmarks/device_throughput.py --device cuda --tasks $tasks --sizes 1000 4096 \
    --train-sizes 1000 --train-backends $train --steps 10 --out "$OUT/device_throughput_$group.json" \
    2>&1 | tee "$OUT/throughput_$group.log"
done
