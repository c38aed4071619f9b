#!/usr/bin/env bash
# Regenerate the two reports kept in docs/ with the project's own commands, from the
# repository root (each report's "Reproduce" section names the same commands):
#   docs/results     reproducing the paper: compare --all-scenarios --robustness 30 --tradeoff
#   docs/deployment  tuning for deployment: the default pareto run, then compare --deployment
# About ten minutes on two cores. The bags, worker logs and checkpoints the commands write
# (over 100 MB) are removed at the end: the repository keeps the reports, their tables,
# figures and run files.
set -eo pipefail
cd "$(dirname "$0")/.."
source env.sh   # before `set -u`: the ROS setup scripts read unset variables
set -u

# what the commands write (compare refuses a directory that holds a bag, the optimizer one
# that holds a run)
for report in docs/results docs/deployment; do
    rm -rf "$report"/{bag,logs,figures,report.md,metrics.csv,metrics.json}
done
rm -rf docs/results/ga_* docs/deployment/pareto_run docs/deployment/realtime_check

ros2 run cyl_arm_ga compare --all-scenarios --robustness 30 --tradeoff \
    --output-dir docs/results
ros2 run cyl_arm_ga optimizer --ros-args -p objective:=pareto \
    -p output_dir:=docs/deployment/pareto_run
ros2 run cyl_arm_ga compare --scenarios 1khz_deploy 1khz_deploy_disturbed \
    --gains-file docs/deployment/pareto_run/best_gains.yaml \
    --deployment docs/deployment/pareto_run --output-dir docs/deployment

find docs/results docs/deployment -type d \( -name bag -o -name logs \) -prune \
    -exec rm -rf {} +
find docs/results docs/deployment \( -name checkpoint.json -o -name '*.log' \) -delete
if grep -rnE '(^|[ `(])/(work|tmp|home|root)/' docs/results docs/deployment; then
    echo 'regenerate_reports: an absolute path in the reports (above)' >&2
    exit 1
fi
