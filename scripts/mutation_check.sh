#!/usr/bin/env bash
# Shows that the Stable-Baselines3 fidelity test (tests/sb3_fidelity.rs) fails when the update is
# wrong: each mutation below is a deliberate bug, applied alone to a scratch copy of the committed
# source (HEAD); the test must fail on every one, and pass on the unchanged copy. Each mutation
# names an exact piece of code that must occur once, so a refactor that moves it makes this script
# stop rather than test nothing. Prints a table (also written to results/mutation_check.txt).
#
#   bash scripts/mutation_check.sh        # ~1 min per mutation on 2 cores once warm
#   bash scripts/mutation_check.sh --sites  # only checks that every mutation's code is there (a test runs it)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
export CARGO_TARGET_DIR="$repo/target/mutation"
out="$repo/results/mutation_check.txt"

# The committed tree (HEAD), so edits in progress never leak into the check.
fresh_copy() {
  rm -rf "$scratch/tree" && mkdir -p "$scratch/tree"
  git -C "$repo" archive HEAD src tests scripts python Cargo.toml Cargo.lock build.rs .cargo | tar -x -C "$scratch/tree"
  ln -s "$repo/.mujoco" "$scratch/tree/.mujoco"
  [ -d "$repo/.mkl" ] && ln -s "$repo/.mkl" "$scratch/tree/.mkl"
  return 0
}

# The mutations: (name, file, exact original, replacement). `mutate count`, `mutate name N`,
# `mutate file N`, `mutate apply N TREE`.
mutate() {
  python3 - "$@" <<'EOF'
import sys
M = [
    ("SAC's 1/2 on the critic loss dropped", "src/learning/sac.rs",
     "sqr()?.sum_keepdim(1)?.mean_all()? * 0.5)?", "sqr()?.sum_keepdim(1)?.mean_all()? * 1.0)?"),
    ("no Polyak update", "src/learning/params.rs",
     "((1.0 - tau) as f32, tau as f32)", "{ let _ = tau; (1.0, 0.0) }"),
    ("TD3 policy delay 1", "src/learning/td3.rs",
     "let delayed = agent.updates.is_multiple_of(agent.hp.policy_delay());", "let delayed = agent.updates.is_multiple_of(1);"),
    ("gamma ignored", "src/learning/agent.rs",
     "(not_done * next_value)?.affine(self.hp.gamma, 0.0)?", "(not_done * next_value)?.affine(1.0, 0.0)?"),
    ("target smoothing not clipped", "src/learning/td3.rs",
     "Ok(agent.target_noise(rows, std)?.clamp(-clip, clip)?)", "{ let _ = clip; Ok(agent.target_noise(rows, std)?) }"),
    ("alpha taken after its step", "src/learning/sac.rs",
     "    let alpha = entropy.alpha()?;\n    let log_alpha = entropy.log_alpha.vars[0].as_tensor();\n"
     "    let ent_loss = (log_alpha.broadcast_mul(&logp_pi.detach().affine(1.0, entropy.target)?)?.mean_all()? * -1.0)?;\n"
     "    entropy.opt.minimize(&entropy.log_alpha, &ent_loss)?;\n",
     "    let log_alpha = entropy.log_alpha.vars[0].as_tensor();\n"
     "    let ent_loss = (log_alpha.broadcast_mul(&logp_pi.detach().affine(1.0, entropy.target)?)?.mean_all()? * -1.0)?;\n"
     "    entropy.opt.minimize(&entropy.log_alpha, &ent_loss)?;\n    let alpha = entropy.alpha()?;\n"),
    ("the CNN's second convolution's weight gradient zeroed", "src/learning/conv.rs",
     "let dw = if param_grads::write_slice(sink, w, &dw)? {",
     "let dw = if param_grads::write_slice(sink, w, &if self.c > 1 { vec![0.0; dw.len()] } else { dw.clone() })? {"),
    ("SAC's next-state entropy term dropped", "src/learning/sac.rs",
     "agent.bellman(batch, &(next_q - (next_logp * alpha)?)?)?", "{ let _ = next_logp; agent.bellman(batch, &next_q)? }"),
    ("done flags ignored", "src/learning/agent.rs",
     "let not_done = batch.done.affine(-1.0, 1.0)?;", "let not_done = batch.done.ones_like()?;"),
    ("weights stepped in the backward not averaged into their targets", "src/learning/param_grads.rs",
     "step(t, s1, s2, g_piece, a);", "{ let _ = a; step(t, s1, s2, g_piece, None); }"),
    ("a piece's gradient added to the last one's instead of overwriting it", "src/learning/param_grads.rs",
     "let made = make(g_piece, rows, false, threads);", "let made = make(g_piece, rows, true, threads);"),
    ("Adam's first-moment bias correction dropped", "src/learning/adam.rs",
     "step_size: (lr / bc1) as f32", "step_size: { let _ = bc1; lr as f32 }"),
]
cmd = sys.argv[1]
if cmd == "sites":
    bad = [f"{rel}: '{name}' expects one occurrence, found {open(f'{sys.argv[2]}/{rel}').read().count(old)}"
           for name, rel, old, new in M if open(f"{sys.argv[2]}/{rel}").read().count(old) != 1]
    print("\n".join(bad) if bad else f"all {len(M)} mutation sites found once")
    sys.exit(1 if bad else 0)
elif cmd == "count":
    print(len(M))
elif cmd in ("name", "file"):
    print(M[int(sys.argv[2])][0 if cmd == "name" else 1])
elif cmd == "apply":
    name, rel, old, new = M[int(sys.argv[2])]
    path = f"{sys.argv[3]}/{rel}"
    text = open(path).read()
    n = text.count(old)
    if n != 1:
        sys.exit(f"mutation_check: '{name}' expects exactly one occurrence in {rel}, found {n}: {old!r}")
    open(path, "w").write(text.replace(old, new))
EOF
}

if [ "${1:-}" = --sites ]; then
  mutate sites "$repo"
  exit
fi

# The fidelity comparisons only: the test that checks the mutation sites exist would fail on
# every mutated tree for its own reason.
run_test() {
  (cd "$scratch/tree" && cargo test --release --test sb3_fidelity -- --skip every_mutation_of_the_mutation_check 2>&1) > "$scratch/log"
}

first_failure() {
  grep -m1 -A1 "panicked at" "$scratch/log" | tail -n1 | cut -c1-140
}

fresh_copy
{
  echo "# scripts/mutation_check.sh: tests/sb3_fidelity.rs against deliberate bugs ($(date -u +%Y-%m-%d), commit $(git -C "$repo" rev-parse --short HEAD))"
  if run_test; then echo "unchanged source: passes"; else echo "unchanged source: FAILS (the check means nothing)"; cat "$scratch/log"; exit 1; fi
  echo
  echo "| mutation | file | fidelity test | first failed assertion |"
  echo "| --- | --- | --- | --- |"
} | tee "$out"

survived=0
n=$(mutate count)
for ((i = 0; i < n; i++)); do
  name=$(mutate name "$i"); file=$(mutate file "$i")
  fresh_copy
  mutate apply "$i" "$scratch/tree"
  if run_test; then
    verdict="PASSES (bug not caught)"; why=""; survived=$((survived + 1))
  elif grep -q "panicked at" "$scratch/log"; then
    verdict="fails"; why=$(first_failure)
  else
    verdict="DID NOT BUILD"; why=$(grep -m1 "^error" "$scratch/log" | cut -c1-140); survived=$((survived + 1))
  fi
  echo "| $name | $file | $verdict | ${why//|/\\|} |" | tee -a "$out"
done
echo | tee -a "$out"
echo "$((n - survived)) of $n mutations make the fidelity test fail" | tee -a "$out"
[ "$survived" -eq 0 ]
