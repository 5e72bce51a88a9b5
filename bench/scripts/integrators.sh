#!/bin/bash
# The integrators against each other on the embedded scenes and the 10k and 100k
# livers (BENCHMARKS.md, 2026-12-24 evening). Run from the repository root after
# `cargo build --release -p viscera-cli`; prints median ms per frame.
# Alternated runs, pinned, one thread unless said.
B=${VISCERA:-target/release/viscera}
ms() { "$@" 2>&1 | grep -E 'ms/frame' | awk '{print $3}'; }
for rep in 1 2 3; do
  echo "rep $rep"
  echo " liver650 explicit default: $(ms taskset -c 1 $B run --scene liver --threads 1)"
  echo " liver650 constraint 8x4:   $(ms taskset -c 1 $B run --scene liver --threads 1 --spring-mode constraint)"
  echo " liver650 vbd 8x4:          $(ms taskset -c 1 $B run --scene liver --threads 1 --spring-mode vbd)"
  echo " liver650 vbd 2x4:          $(ms taskset -c 1 $B run --scene liver --threads 1 --spring-mode vbd --substeps 2)"
  echo " liver650 vbd 1x4:          $(ms taskset -c 1 $B run --scene liver --threads 1 --spring-mode vbd --substeps 1)"
  echo " chole explicit default:    $(ms taskset -c 1 $B run --threads 1)"
  echo " chole vbd 1x4:             $(ms taskset -c 1 $B run --threads 1 --spring-mode vbd --substeps 1)"
  echo " chole vbd 1x2:             $(ms taskset -c 1 $B run --threads 1 --spring-mode vbd --substeps 1 --iterations 2)"
done
for n in 10000 100000; do
  for t in 1 2; do
    pin="taskset -c 1"; [ $t = 2 ] && pin="taskset -c 0,1"
    echo " liver$n vbd 1x8 t$t:       $(ms $pin $B run --scene liver --nodes $n --threads $t --spring-mode vbd --substeps 1 --iterations 8 --frames 20)"
    echo " liver$n constraint 8x4 t$t: $(ms $pin $B run --scene liver --nodes $n --threads $t --spring-mode constraint --frames 20)"
  done
done
