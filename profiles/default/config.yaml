# Local execution (Snakemake uses profiles/default implicitly). Never a cluster executor here.
printshellcmds: true
show-failed-logs: true
# After a crash (power loss, kill -9) the same command resumes: outputs that jobs were still
# writing are made again instead of stopping the run (IncompleteFilesException); the
# Snakefile removes a stale lock itself (a live run's, never: radpano/snakemake_lock.py).
rerun-incomplete: true
