#!/usr/bin/env bash
set -u
source <(sed -n '/^T=/,/^}/p' rank2.sh)
M=/work/main/models
while pgrep -f rank2.sh > /dev/null; do sleep 5; done
run ho_deep-rd_rank400 handover --seeder deep --model $M/handover.safetensors --rand-data-share 0.5 --rank-from 400
run asm_rand-data_rank400 assembly --seeder rand-data --rank-from 400
run asm_deep-rd_rank400 assembly --seeder deep --model $M/assembly.safetensors --rand-data-share 0.5 --rank-from 400
run ho_rand-data_rank400 handover --seeder rand-data --rank-from 400
run asm_rand-data_rank100_d0 assembly --seeder rand-data --rank-from 100 --min-distance 0
run ho_deep-rd_rank100_d0 handover --seeder deep --model $M/handover.safetensors --rand-data-share 0.5 --rank-from 100 --min-distance 0
