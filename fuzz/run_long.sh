#!/bin/sh
# Long fuzzing session: each harness in turn, niced, for the seconds given beside it;
# CPU time per harness is logged (user+sys of the fuzzer process).
#   sh fuzz/run_long.sh rgbe:900 gaussfilt:1200 ...     (from the repository root)
cd "$(dirname "$0")" || exit 1
mkdir -p ../build/fuzz/logs artifacts
for spec in "$@"; do
  h=fuzz_${spec%%:*}; t=${spec##*:}
  dict=""; test -f dict/$h.dict && dict=-dict=dict/$h.dict
  log=../build/fuzz/logs/$h.$(date +%H%M).log
  echo "$(date -u +%FT%TZ) start $h $t s" >> ../build/fuzz/logs/session.log
  /usr/bin/env python3 - "$log" nice -n 10 ../build/fuzz/$h -timeout=20 -rss_limit_mb=2048 \
      -close_fd_mask=3 -print_final_stats=1 -max_total_time=$t -artifact_prefix=artifacts/$h- \
      $dict corpus/$h <<'PY'
import resource, subprocess, sys
log = open(sys.argv[1], "w")
rc = subprocess.run(sys.argv[2:], stdout=log, stderr=log).returncode
ru = resource.getrusage(resource.RUSAGE_CHILDREN)
print(f"rc {rc} cpu_s {ru.ru_utime + ru.ru_stime:.0f}", file=log)
PY
  echo "$(date -u +%FT%TZ) end $h $(tail -1 $log)" >> ../build/fuzz/logs/session.log
done
