#!/usr/bin/env bash
set -u
source <(sed -n '/^T=/,/^}/p' rank2.sh)
M=/work/main/models
run asm_deep-mix_rank assembly --seeder deep --model $M/assembly.safetensors --rand-share 0.5 --rank-from 100
run ho_deep-mix_rank handover --seeder deep --model $M/handover.safetensors --rand-share 0.5 --rank-from 100
run asm_rand_rank assembly --seeder rand --rank-from 100
run ho_rand_rank handover --seeder rand --rank-from 100
