#!/usr/bin/env bash
# One stage of the cpsim pipeline on Slurm (docs/cluster.md). tools/cluster/slurm-submit
# submits the four stages as a chain:
#   render  array job   each task renders its shard (--shard auto) into shards/render-<task>
#   merge   one job     after every render task succeeded: shards/render-* -> data
#   infer   array job   each task infers its shard of data into shards/pred-<task>
#   eval    one job     shards/pred-* -> pred, then evaluates pred against data -> report
# Usage: sbatch [--array=0-N-1] cpsim.sbatch render|merge|infer|eval
# It runs in the job's working directory (sbatch --chdir: a folder on a shared file
# system), with paths relative to it, so that every output is byte-identical to a
# single-machine run of the same commands in one folder. Settings come from the
# environment (sbatch exports the submitting shell's):
#   CPSIM         the cpsim binary, an absolute path (default: cpsim on PATH)
#   CPSIM_SCENE   scene file (absolute path) or built-in name   CPSIM_FRAMES  frames
#   CPSIM_SEED    dataset seed (default: the scene's)
#   CPSIM_RENDER_ARGS, CPSIM_INFER_ARGS, CPSIM_EVAL_ARGS  extra options of each stage
# A task that fails exits non-zero, so Slurm marks it FAILED and the stages that
# depend on it are cancelled; rerunning the chain keeps every complete frame
# (render --resume) and redoes only what is missing.
#SBATCH --job-name=cpsim
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=logs/%x-%A_%a.out
set -euo pipefail

stage=${1:?usage: cpsim.sbatch render|merge|infer|eval}
cpsim=${CPSIM:-cpsim}
threads=${SLURM_CPUS_PER_TASK:-1}
task=${SLURM_ARRAY_TASK_ID:-}
echo "cpsim.sbatch: $stage, job ${SLURM_JOB_ID:-?} task ${task:--} on $(hostname -s), restart ${SLURM_RESTART_COUNT:-0}, $(date -u +%FT%TZ)"

need_task() {
  if [ -z "$task" ]; then
    echo "cpsim.sbatch: the $stage stage is an array job (sbatch --array=0-N-1)" >&2
    exit 2
  fi
}

# shellcheck disable=SC2086  # the *_ARGS variables are lists of options
case "$stage" in
  render)
    need_task
    seed=()
    [ -n "${CPSIM_SEED:-}" ] && seed=(--seed "$CPSIM_SEED")
    "$cpsim" render --scene "${CPSIM_SCENE:?}" --frames "${CPSIM_FRAMES:?}" "${seed[@]}" \
      --out "shards/render-$task" --shard auto --resume --progress lines --threads "$threads" \
      ${CPSIM_RENDER_ARGS:-}
    ;;
  merge)
    "$cpsim" merge --force --out data shards/render-*
    ;;
  infer)
    need_task
    "$cpsim" infer --data data --out "shards/pred-$task" --shard auto --force --threads "$threads" \
      ${CPSIM_INFER_ARGS:-}
    ;;
  eval)
    "$cpsim" merge --force --out pred shards/pred-*
    "$cpsim" eval --data data --pred pred --out report --force ${CPSIM_EVAL_ARGS:-}
    echo "cpsim.sbatch: report in $(pwd)/report"
    ;;
  *)
    echo "cpsim.sbatch: unknown stage '$stage' (render, merge, infer, eval)" >&2
    exit 2
    ;;
esac
