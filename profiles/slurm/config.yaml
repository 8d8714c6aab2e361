# radpano on a SLURM cluster, through Snakemake's SLURM executor plugin
# (snakemake-executor-plugin-slurm, pinned in requirements.txt):
#
#   snakemake --profile profiles/slurm all
#   snakemake --profile profiles/slurm all --configfile config/paper.yaml
#
# Run it on the login node, from the directory that holds results/ (a file system the
# compute nodes share), with the project's .venv and build/bin reachable at the same path on
# the nodes. Each job (or group of jobs, below) becomes one `sbatch` job, its SLURM log in
# .snakemake/slurm_logs/ (kept when it fails).
# To try it without a cluster: bin/slurm-local start (a real single-node SLURM here).
#
# What to change for your cluster (`sinfo -s` lists partitions, `sacctmgr show assoc
# user=$USER` your accounts, `scontrol show partition` the limits):
#   - slurm_partition below: your partition (delete the line to use the cluster's default);
#   - slurm_account: add it under default-resources when your cluster requires one
#     (slurm_account: "myproject"); without it the plugin guesses one from sacct, or submits
#     without (its slurm-no-account setting has no effect in plugin 2.8.0);
#   - mem_mb / runtime (minutes) / threads: within your partition's limits (MaxTime,
#     MaxMemPerNode, CPUs per node); the paper-size renders are the long ones;
#   - jobs: how many jobs may be queued or running at once (your QOS's MaxSubmitJobs).

executor: slurm
jobs: 100
printshellcmds: true
show-failed-logs: true
# outputs written on a compute node can take a while to appear on the login node's view of
# a network file system
latency-wait: 60
# Resuming: a job SLURM cancelled, pre-empted or timed out (or a node lost) is submitted
# again, at most this many times, within the run; outputs left by a job killed mid-write,
# or by a whole run killed (the login node's snakemake), are made again by the next run
# (a stale lock is removed by the Snakefile; radpano/snakemake_lock.py).
retries: 2
rerun-incomplete: true

default-resources:
  slurm_partition: "radpano"   # bin/slurm-local's partition: change to yours
  mem_mb: 1000
  runtime: 30

# Chains of short jobs that run one after the other go to SLURM as one job each (one queue
# wait instead of several): the scene (luminaires, octree, calibration, calibrated
# luminaires and octree), and each render's tiles assembled into a picture, then filtered
# or copied into its stages. (Each rule in a group still starts its own Snakemake inside
# the job, a few seconds each.) Delete a line to give that rule jobs of its own.
groups:
  luminaires: scene
  octree: scene
  plan: scene          # between the nominal luminaire and the calibration: same group
  photon_map: scene    # likewise (rules/pmap.smk: the calibration reads the photon map)
  scene_check: scene   # the guard rails: between the octree and the calibration
  calibrate: scene
  assemble: picture
  stage_unfiltered: picture
  filter: picture

# Per-rule resources; they replace a rule's own `resources:`. Entries for rules the workflow
# does not have are ignored by Snakemake, so one profile serves the workflow before and
# after its stages were split into tiles. Rules not named here get default-resources.
set-resources:
  # scene preparation and checks: small and short
  luminaires:
    mem_mb: 500
    runtime: 10
  octree:
    mem_mb: 1000
    runtime: 10
  calibrate:
    mem_mb: 1000
    runtime: 60
  trace_points:
    mem_mb: 1000
    runtime: 60
  validate:
    mem_mb: 1000
    runtime: 60
  # one whole-picture render (stage A, in the workflow before tiles)
  render_A:
    mem_mb: 2000
    runtime: 720
  # the frozen lighting solution (ambient file) every stage renders with
  overture:
    mem_mb: 4000
    runtime: 720
  # one tile of a stage's render: many of these run side by side
  render_tile:
    mem_mb: 2000
    runtime: 360
  # tiles concatenated into one picture, the Gaussian filter, the device tone map:
  # streaming tools, single-threaded
  assemble:
    mem_mb: 2000
    runtime: 60
  filter:
    mem_mb: 2000
    runtime: 120
  tonemap:
    mem_mb: 2000
    runtime: 60

# CPUs per job (sbatch --cpus-per-task). Every rule runs one single-threaded process today
# (rtrace without -n, the streaming C tools): more CPUs would sit idle, and a job asking for
# more than a node has pends for ever ("PartitionConfig"). Raise overture/render_tile only
# with a rule that hands {threads} to its tool.
set-threads:
  overture: 1
  render_tile: 1
  render_A: 1
  assemble: 1
  filter: 1
  tonemap: 1

# Job states come from `squeue`, not `sacct`: clusters without accounting
# (AccountingStorageType=accounting_storage/none, like bin/slurm-local's) have a
# `sacct` command that only answers "Slurm accounting storage is disabled". squeue shows a
# finished job for MinJobAge seconds (300 by default; ask your admins): the plugin falls back
# to sacct when MinJobAge < 3 x the initial status interval below, so keep that small. On a
# cluster with accounting, `sacct` is the more robust choice (and gives failure reasons).
slurm-status-command: squeue
# first status check this many seconds after a submission (the plugin's default, 40, adds
# 40 s to every level of the DAG); later checks back off by 10 s up to 180 s on their own
slurm-init-seconds-before-status-checks: 1
