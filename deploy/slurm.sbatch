#!/bin/bash
# A Slurm job array over one manifest: each task renders its shard (--shard auto reads
# SLURM_ARRAY_TASK_ID, _COUNT and _MIN), writing out/records-I-of-N.jsonl; rerunning a
# task resumes it. Then, once every task is done:
#   ashade batch manifest.jsonl --out out --merge out/records-*-of-16.jsonl
#
#   sbatch deploy/slurm.sbatch manifest.jsonl out
#SBATCH --job-name=ashade-batch
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --gres=gpu:1
#SBATCH --time=01:00:00
#SBATCH --requeue
set -euo pipefail
manifest="${1:?usage: sbatch slurm.sbatch MANIFEST OUT}"
out="${2:?usage: sbatch slurm.sbatch MANIFEST OUT}"
# Exit 4 means some items failed; each has its record, so the task itself succeeded.
ashade batch "$manifest" --out "$out" --shard auto -q || [ $? -eq 4 ]
