# Local execution (Snakemake uses profiles/default implicitly). Never a cluster executor here.
printshellcmds: true
show-failed-logs: true
