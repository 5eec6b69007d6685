#!/usr/bin/env bash
# Contracts of wirefit-sim and wirefit-inspect (ARCHITECTURE §5): JSON keys,
# exact exit codes for bad input, and a snapshot written by one program
# analysed by the other.
set -euo pipefail
sim=$1
inspect=$2
server=${3:-}
keygen=${4:-}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
expect_code() {  # expected-code command...
  local want=$1; shift
  set +e; "$@" >"$dir/out" 2>"$dir/err"; local got=$?; set -e
  [ "$got" -eq "$want" ] || fail "'$*' exited $got, expected $want: $(cat "$dir/err")"
}
json_has() {  # file key...
  python3 - "$@" <<'PY'
import json, sys
doc = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
for key in sys.argv[2:]:
    if key not in doc: sys.exit(f"missing key {key} in {doc}")
PY
}

# A short boat run with output directory and JSON summary.
"$sim" boat --runs 2 --targets 4 --steps-per-target 50 --thinks 20 --out "$dir/run" --json >"$dir/sim.json"
json_has "$dir/sim.json" task score_name lower_is_better scores median baseline random
for f in summary.json run_0.csv run_1.csv run_0.wfs run_1.wfs; do [ -s "$dir/run/$f" ] || fail "missing $f"; done
[ "$(wc -l <"$dir/run/run_0.csv")" -eq 5 ] || fail "run_0.csv should have a header and 4 targets"
python3 - "$dir/sim.json" <<'PY'
import json, sys
doc = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert doc["parameters"]["reward_transform"] is True, doc["parameters"]
# The defaults of the learner's open choices are recorded.
assert doc["parameters"]["boat_integration"] == "semi-implicit", doc["parameters"]
assert doc["parameters"]["wire_bound"] == 0.9 and doc["parameters"]["train_newest"] is False, doc["parameters"]
assert doc["parameters"]["rate_counts_bias"] is False, doc["parameters"]
for run in doc["run_details"]:
    for who in (run, run["baseline"], run["random"]):
        m = who["metrics"]
        assert m["scored_reward"] < 0 and m["scored_thrust_energy"] >= 0, m
    assert run["baseline"]["score"] < run["random"]["score"], run
PY
"$sim" boat --runs 1 --targets 2 --steps-per-target 20 --thinks 5 --no-reward-transform --json >"$dir/raw.json"
# The derivative method (§4.4.8) and a small replay buffer, whose overwritten experiences are counted.
"$sim" boat --runs 1 --targets 3 --steps-per-target 20 --thinks 5 --derivatives finite-difference-top \
  --replay-capacity 25 --boat-integration world-momentum --wire-bound 0.5 --train-newest --json >"$dir/small.json"
python3 - "$dir/small.json" <<'PY'
import json, sys
d = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
p = d["parameters"]
assert p["derivatives"] == "finite-difference-top" and p["replay_capacity"] == 25, p
assert p["boat_integration"] == "world-momentum" and p["wire_bound"] == 0.5 and p["train_newest"] is True, p
assert p["boat_baseline_gain"] == 1.0 and p["boat_baseline_thrust_limit"] == 0.5, p
learner = d["run_details"][0]["learner"]
assert learner["stored"] == 57 and learner["replay_overwritten"] == 57 - 25, learner  # 60 steps, 3 new targets
PY
# --defaults client starts from client_parameters(); an option given beside it
# still wins, before or after it; the summary records which set it started from.
"$sim" pendulum --runs 1 --train-steps 200 --thinks 5 --defaults client --json >"$dir/client.json"
"$sim" pendulum --runs 1 --train-steps 200 --thinks 5 --gamma 0.8 --defaults=client --hidden 12 --json >"$dir/client_set.json"
"$sim" pendulum --runs 1 --train-steps 200 --thinks 5 --json >"$dir/thesis.json"
"$sim" pendulum --runs 1 --train-steps 200 --thinks 5 --defaults client-thesis --json >"$dir/client_thesis.json"
"$sim" pendulum --runs 1 --train-steps 200 --thinks 5 --algorithm modern --batch 32 --n-step 3 --json >"$dir/switched.json"
python3 - "$dir/client.json" "$dir/client_set.json" "$dir/thesis.json" "$dir/client_thesis.json" "$dir/switched.json" <<'PY'
import json, sys
client, given, thesis, old, switched = (json.loads(open(f).read().strip().splitlines()[-1])["parameters"] for f in sys.argv[1:])
assert client["defaults"] == "client" and thesis["defaults"] == "thesis", (client, thesis)
assert (client["algorithm"], client["scaling"], client["gamma"], client["k"], client["hidden"], client["hidden2"],
        client["batch"], client["twin"], client["reward_transform"], client["exploration_kind"]) == \
    ("modern", "following", 0.99, 1.0, 64, 64, 64, True, False, "correlated"), client
assert (old["algorithm"], old["scaling"], old["gamma"], old["k"], old["hidden"], old["wire_bound"]) == \
    ("thesis", "online", 0.9, 0.3, 20, 0.95), old
assert (thesis["algorithm"], thesis["scaling"], thesis["gamma"], thesis["k"], thesis["hidden"], thesis["wire_bound"]) == \
    ("thesis", "none", 0.8, 0.2, 10, 0.9), thesis
assert (given["gamma"], given["hidden"], given["k"], given["scaling"]) == (0.8, 12, 1.0, "following"), given
assert (switched["algorithm"], switched["batch"], switched["n_step"], switched["gamma"]) == ("modern", 32, 3, 0.8), switched
PY
expect_code 2 "$sim" pendulum --algorithm actor-critic
grep -q "algorithm" "$dir/err" || fail "--algorithm actor-critic: $(cat "$dir/err")"
expect_code 2 "$sim" pendulum --defaults client --batch 0
grep -q "batch" "$dir/err" || fail "--batch 0: $(cat "$dir/err")"
expect_code 2 "$sim" pendulum --defaults tuned
grep -q "defaults" "$dir/err" || fail "--defaults tuned: $(cat "$dir/err")"
# Delays and a vetoing safety system (§5.4) are counted in the summary.
"$sim" track1d --runs 1 --steps 300 --thinks 5 --limit 0.3 --sensing-delay 1 --actuation-delay 1 --json >"$dir/veto.json"
python3 - "$dir/veto.json" <<'PY'
import json, sys
d = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert d["parameters"]["sensing_delay"] == 1 and d["parameters"]["actuation_delay"] == 1, d["parameters"]
assert d["parameters"]["pending_commands_in_state"] is True
run = d["run_details"][0]
assert run["vetoed"] > 0 and 0 < run["learner"]["vetoes"] <= run["vetoed"], run
assert run["invalid"] == 1, run  # the step before the first reading arrived
PY
"$sim" boat --runs 1 --targets 2 --steps-per-target 20 --thinks 5 --sensing-delay 2 --mirror 0.5 --no-pending-commands >/dev/null
python3 -c 'import json,sys; d=json.loads(open(sys.argv[1]).read().splitlines()[-1]); assert d["parameters"]["reward_transform"] is False' "$dir/raw.json"

# Every task runs, with the contract keys, an output directory and traces.
"$sim" cartpole --runs 2 --attempts 5 --step-budget 400 --thinks 5 --mirror 0.5 --out "$dir/cart" --trace --json >"$dir/cart.json"
json_has "$dir/cart.json" task score_name lower_is_better scores median baseline random run_details
[ -s "$dir/cart/run_1_trace.csv" ] || fail "missing cartpole trace"
"$sim" track1d --runs 1 --steps 300 --thinks 5 --passive-steps 100 --json >"$dir/track.json"
python3 - "$dir/cart.json" "$dir/track.json" <<'PY'
import json, sys
cart = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
track = json.loads(open(sys.argv[2]).read().strip().splitlines()[-1])
assert cart["task"] == "cartpole" and cart["lower_is_better"] is False, cart
assert len(cart["scores"]) == 2 and all(r["steps"] <= 400 for r in cart["run_details"]), cart
assert cart["parameters"]["mirror"] == 0.5
assert track["task"] == "track1d" and track["lower_is_better"] is True
assert "score_after_passive" in track["run_details"][0]["metrics"], track
PY
"$sim" boat --runs 1 --targets 3 --steps-per-target 20 --thinks 5 --phantom 1 --out "$dir/boattrace" --trace >/dev/null
[ "$(head -1 "$dir/boattrace/run_0_trace.csv")" = "target,x,y,heading,target_x,target_y" ] || fail "boat trace header"
[ "$(wc -l <"$dir/boattrace/run_0_trace.csv")" -eq 61 ] || fail "boat trace should have 60 steps"

snap="$dir/run/run_0.wfs"
"$inspect" info "$snap" --json >"$dir/info.json"
json_has "$dir/info.json" inputs hidden wires actions smoothing wire_bound train_newest rate_counts_bias
"$inspect" wires "$snap" --state 1,0,0,0,0,0,0 --json >"$dir/wires.json"
python3 - "$dir/wires.json" <<'PY'
import json, sys
w = json.load(open(sys.argv[1]))["wires"]
assert len(w) == 9 and all(len(x["action"]) == 2 and -1 <= x["q"] <= 1 for x in w), w
PY
"$inspect" q "$snap" --state 1,0,0,0,0,0,0 --action 0.5,0.5 --json >"$dir/q.json"
json_has "$dir/q.json" q
"$inspect" policy "$snap" --state 1,0,0,0,0,0,0 --json >"$dir/policy.json"
json_has "$dir/policy.json" action value
# The greedy value is the top wire's q (§3.2).
python3 - "$dir/wires.json" "$dir/policy.json" <<'PY'
import json, sys
w = json.load(open(sys.argv[1]))["wires"]; p = json.load(open(sys.argv[2]))
top = max(w, key=lambda x: x["q"])
assert top["q"] == p["value"] and top["action"] == p["action"], (top, p)
PY
"$inspect" sweep "$snap" --state 1,0,0,0,0,0,0 --component 0 --steps 5 >"$dir/sweep.csv"
[ "$(wc -l <"$dir/sweep.csv")" -eq 6 ] || fail "sweep should print a header and 5 rows"
"$inspect" surface "$snap" --state 1,0,0,0,0,0,0 --steps 4 >"$dir/surface.csv"
[ "$(wc -l <"$dir/surface.csv")" -eq 17 ] || fail "surface should print a header and 4x4 rows"
# The surface's Q at an action equals what q reports for it.
want=$("$inspect" q "$snap" --state 1,0,0,0,0,0,0 --action -1,1)
got=$(grep '^-1,1,' "$dir/surface.csv" | cut -d, -f3)
[ "$want" = "$got" ] || fail "surface Q $got differs from q $want"

# --realtime paces the boat at its 0.1 s control period: 10 steps take at least 0.9 s.
t0=$(date +%s%N)
"$sim" boat --realtime --targets 1 --steps-per-target 10 --thinks 5 >/dev/null
elapsed_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
[ "$elapsed_ms" -ge 900 ] || fail "--realtime run took only ${elapsed_ms} ms"

# Bad input: exact exit codes, clear messages.
expect_code 3 "$inspect" policy "$snap" --state 1,0,0
grep -q wrong_size "$dir/err" || fail "wrong_size not named"
expect_code 3 "$inspect" policy "$snap" --state nan,0,0,0,0,0,0
grep -q not_finite "$dir/err" || fail "not_finite not named"
expect_code 1 "$inspect" policy "$snap" --state 1,x,0
head -c 100 "$snap" >"$dir/truncated.wfs"
expect_code 2 "$inspect" info "$dir/truncated.wfs"
grep -q truncated "$dir/err" || fail "truncated not named"
printf 'not a snapshot at all, just text' >"$dir/text.wfs"
expect_code 2 "$inspect" info "$dir/text.wfs"
grep -q bad_magic "$dir/err" || fail "bad_magic not named"
expect_code 2 "$sim" nosuchtask
expect_code 2 "$sim" boat --k 0
expect_code 2 "$sim" boat --agent dds://0/robots        # a DDS partition, but no key
grep -q "key" "$dir/err" || fail "dds:// without a key not explained: $(cat "$dir/err")"
expect_code 2 "$sim" boat --agent dds://300/robots --insecure   # no such domain
grep -q "domain" "$dir/err" || fail "a bad domain not named: $(cat "$dir/err")"
expect_code 2 "$sim" boat --agent dds://0/a*b --insecure
expect_code 2 "$sim" boat --follow worst
expect_code 2 "$sim" boat --agent tcp://127.0.0.1:1
expect_code 2 "$sim" boat --agent udp://127.0.0.1:99999
expect_code 2 "$sim" boat --agent udp://127.0.0.1:7700 --mirror 0.5   # replays happen on the server
key=""
if [ -n "$keygen" ]; then
  # wirefit-keygen: a new owner-only key file; never overwrites; bad usage exits 2.
  expect_code 0 "$keygen" "$dir/session.key"
  [ "$(stat -c %a "$dir/session.key")" = 600 ] || fail "the key file is not mode 600"
  grep -Eqx '[0-9a-f]{64}' "$dir/session.key" || fail "the key file is not 64 hexadecimal digits"
  before=$(cat "$dir/session.key")
  expect_code 1 "$keygen" "$dir/session.key"
  [ "$(cat "$dir/session.key")" = "$before" ] || fail "wirefit-keygen overwrote a key"
  expect_code 2 "$keygen"
  expect_code 0 "$keygen" --signing "$dir/server.sign"   # a signing key and its public key
  [ "$(stat -c %a "$dir/server.sign")" = 600 ] || fail "the signing key is not mode 600"
  [ "$(stat -c %a "$dir/server.sign.pub")" = 644 ] || fail "the public key is not mode 644"
  grep -Eqx 'wirefit-signing-public-key [0-9a-f]{64}' "$dir/server.sign.pub" || fail "the public key file is not its prefix and 64 hexadecimal digits"
  rm "$dir/server.sign"
  expect_code 1 "$keygen" --signing "$dir/server.sign"   # FILE.pub exists: nothing overwritten
  [ ! -e "$dir/server.sign" ] || fail "wirefit-keygen --signing wrote a key beside an existing FILE.pub"
  expect_code 0 "$keygen" --signing "$dir/signing.key"
  # A deployment in one step: the master key, the signing key and its public key, owner-only but the last.
  expect_code 0 "$keygen" --deployment "$dir/deploy"
  [ "$(stat -c %a "$dir/deploy/master.key")" = 600 ] || fail "the deployment's master key is not mode 600"
  [ "$(stat -c %a "$dir/deploy/signing.key")" = 600 ] || fail "the deployment's signing key is not mode 600"
  [ "$(stat -c %a "$dir/deploy/signing.key.pub")" = 644 ] || fail "the deployment's public key is not mode 644"
  grep -q "every robot pins it" "$dir/out" || fail "wirefit-keygen --deployment does not say what goes where: $(cat "$dir/out")"
  grep -q -- "--robot ID" "$dir/out" || fail "wirefit-keygen --deployment does not say how to make a robot key: $(cat "$dir/out")"
  expect_code 1 "$keygen" --deployment "$dir/deploy"   # exists: nothing overwritten
  expect_code 2 "$keygen" --deployment --signing "$dir/deploy2"
  # A robot's key: derived from the master for its session, owner-only, the same every time, its own.
  expect_code 0 "$keygen" --robot 7 --master "$dir/deploy/master.key" "$dir/robot-7.key"
  [ "$(stat -c %a "$dir/robot-7.key")" = 600 ] || fail "the robot key is not mode 600"
  expect_code 0 "$keygen" --robot 7 --master "$dir/deploy/master.key" "$dir/robot-7-again.key"
  cmp -s "$dir/robot-7.key" "$dir/robot-7-again.key" || fail "a robot key is not derived (two differ)"
  expect_code 0 "$keygen" --robot 8 --master "$dir/deploy/master.key" "$dir/robot-8.key"
  ! cmp -s "$dir/robot-7.key" "$dir/robot-8.key" || fail "two sessions' robot keys are equal"
  ! cmp -s "$dir/robot-7.key" "$dir/deploy/master.key" || fail "a robot key is the master key"
  expect_code 1 "$keygen" --robot 7 --master "$dir/deploy/master.key" "$dir/robot-7.key"  # exists: kept
  expect_code 2 "$keygen" --robot 7 "$dir/robot-x.key"                                   # no master
  expect_code 2 "$keygen" --robot 0 --master "$dir/deploy/master.key" "$dir/robot-x.key"  # no session 0
  expect_code 2 "$keygen" --robot 7 --master "$dir/missing.key" "$dir/robot-x.key"
  expect_code 2 "$keygen" --robot 7 --master "$dir/deploy/master.key" --signing "$dir/robot-x.key"
  [ ! -e "$dir/robot-x.key" ] || fail "a refused wirefit-keygen --robot wrote a key"
  # One robot key is one session: several runs need the master key (each run's key derived).
  expect_code 2 "$sim" boat --runs 2 --agent udp://127.0.0.1:1 --key "$dir/robot-7.key" --unpinned
  grep -q "one robot's key, for one session" "$dir/err" || fail "a robot key for two runs not explained: $(cat "$dir/err")"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$dir/robot-7.key" --master-key "$dir/deploy/master.key" --unpinned
  expect_code 1 "$sim" boat --runs 2 --agent udp://127.0.0.1:1 --server-wait 1 --master-key "$dir/deploy/master.key" \
    --server-key "$dir/deploy/signing.key.pub"  # no server answers: a clear error
  key="$dir/session.key"
  expect_code 1 "$sim" boat --agent udp://127.0.0.1:1 --server-wait 1 --key "$key" --server-key "$dir/signing.key.pub"  # no server answers: a clear error
  # A keyed robot pins its server's key, or says --unpinned (loudly).
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --server-wait 1 --key "$key"
  grep -q "pin the servers' public key" "$dir/err" || fail "an unpinned robot not refused with the reason: $(cat "$dir/err")"
  expect_code 1 "$sim" boat --agent udp://127.0.0.1:1 --server-wait 1 --key "$key" --unpinned
  grep -q "warning: --unpinned" "$dir/err" || fail "--unpinned is not loud: $(cat "$dir/err")"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$key" --unpinned --server-key "$dir/signing.key.pub"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --insecure --unpinned
  # The signing seed itself is a secret, not the server's public key; a public key others may rewrite is refused.
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$key" --server-key "$dir/signing.key"
  grep -q "a secret key file, not a public key" "$dir/err" || fail "a seed given as --server-key not explained: $(cat "$dir/err")"
  cp "$dir/signing.key.pub" "$dir/open.pub"; chmod 666 "$dir/open.pub"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$key" --server-key "$dir/open.pub"
  grep -q "writable by group or others" "$dir/err" || fail "a writable public key not explained: $(cat "$dir/err")"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --server-wait 1               # neither a key nor --insecure
  grep -q "key" "$dir/err" || fail "a missing key not explained: $(cat "$dir/err")"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$key" --insecure
  cp "$key" "$dir/open.key"; chmod 644 "$dir/open.key"
  expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$dir/open.key"      # readable by others
  grep -q "readable by group or others" "$dir/err" || fail "an open key not explained: $(cat "$dir/err")"
fi
expect_code 1 "$sim" boat --agent udp://127.0.0.1:1 --server-wait 1 --insecure  # no server answers: a clear error
grep -q "no think server answered" "$dir/err" || fail "no-server error should say so: $(cat "$dir/err")"
# The Nomad: a short servoing run records its plant's options; foraging saves one snapshot per learner.
"$sim" nomad-servo --experiences 200 --evaluations 2 --thinks 5 --json >"$dir/servo.json"
json_has "$dir/servo.json" task scores median baseline random nomad
python3 - "$dir/servo.json" <<'PY'
import json, sys
doc = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert doc["nomad"]["veto_action"] == "turn-away" and doc["nomad"]["max_change"] == 0.1, doc["nomad"]
assert doc["nomad"]["smooth_against"] == "state", doc["nomad"]
assert doc["parameters"]["exploration_kind"] == "task default", doc["parameters"]
assert "experiences_to_criterion" in doc["run_details"][0]["metrics"], doc["run_details"][0]
PY
"$sim" nomad-forage --actions 200 --thinks 5 --out "$dir/forage" --json >"$dir/forage.json"
for f in run_0.wfs run_0_servo.wfs; do [ -s "$dir/forage/$f" ] || fail "missing forage $f"; done
"$inspect" info "$dir/forage/run_0.wfs" --json | grep -q '"inputs":37' || fail "the wander snapshot should have 37 inputs"
"$inspect" info "$dir/forage/run_0_servo.wfs" --json | grep -q '"inputs":6' || fail "the servo snapshot should have 6 inputs"
json_has "$dir/forage.json" task scores
python3 -c "import json,sys; d=json.loads(open(sys.argv[1]).read().splitlines()[-1]); assert set(d['run_details'][0]['learners']) == {'wander', 'servo'}, d['run_details'][0]['learners']" "$dir/forage.json" \
  || fail "forage should report both learners"
# Malformed or missing maps, and options that do not fit, exit 2 naming the problem.
printf 'world 10 10\npillar 1 2\nstart 5 5 0\n' >"$dir/bad.map"
expect_code 2 "$sim" nomad-wander --map "$dir/bad.map"
grep -q "bad.map line 2: 'pillar' needs 3 numbers" "$dir/err" || fail "a bad map not explained: $(cat "$dir/err")"
expect_code 2 "$sim" nomad-wander --map nosuchmap
grep -q "neither a built-in map" "$dir/err" || fail "an unknown map not explained: $(cat "$dir/err")"
expect_code 2 "$sim" nomad-servo --misaligned-camera --mirror 0.5
expect_code 2 "$sim" nomad-servo --camera-tilt 95
expect_code 2 "$sim" nomad-servo --veto-action bounce
# HyDrA: the configuration string sets the shapes; a bad one exits 2 naming the problem; the
# acceleration analysis of Figs 7.19 and 7.22 reads a 1-joint, 1-axis snapshot.
"$sim" hydra --train-actions 150 --evaluate-seconds 2 --thinks 5 --out "$dir/hydra" --json >"$dir/hydra.json"
python3 - "$dir/hydra.json" <<'PY'
import json, sys
doc = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert doc["hydra"]["config"] == "right-verge/right-x" and doc["hydra"]["state_size"] == 4, doc["hydra"]
for key in ("static_rms_px", "static_settle_s", "swing_rms_px", "swing_lag_s"):
    assert key in doc["run_details"][0]["metrics"], key
PY
"$inspect" accel "$dir/hydra/run_0.wfs" --vary joint --joint-speed 0.75 --steps 5 >"$dir/accel.csv"
[ "$(head -1 "$dir/accel.csv")" = "joint_rad,acceleration,pendulum_model,static_model" ] || fail "accel header: $(head -1 "$dir/accel.csv")"
[ "$(wc -l <"$dir/accel.csv")" -eq 6 ] || fail "accel should print 5 points"
expect_code 1 "$inspect" accel "$dir/hydra/run_0.wfs" --vary joint
grep -q "joint-speed" "$dir/err" || fail "accel without the run's joint speed not refused: $(cat "$dir/err")"
# The slopes within 15 degrees of centre are the least-squares fits of the points printed beside them,
# and the accelerations scale with the joint speed given.
"$inspect" accel "$dir/hydra/run_0.wfs" --vary joint --joint-speed 0.75 --steps 41 --json >"$dir/accel.json"
"$inspect" accel "$dir/hydra/run_0.wfs" --vary joint --joint-speed 0.5 --steps 41 --json >"$dir/accel-slow.json"
python3 - "$dir/accel.json" "$dir/accel-slow.json" <<'PY' || fail "accel slopes"
import json, math, sys
doc, slow = (json.loads(open(f).read()) for f in sys.argv[1:3])
assert doc["joint_speed"] == 0.75, doc["joint_speed"]
def fit(field):
    pts = [(p["x"], p[field]) for p in doc["points"] if abs(p["x"]) <= math.radians(15) + 1e-12]
    n = len(pts); mx = sum(x for x, _ in pts) / n; my = sum(y for _, y in pts) / n
    return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
for key, field in (("slope", "acceleration"), ("pendulum_slope", "pendulum_model")):
    assert abs(doc[key] - fit(field)) <= 1e-9 * max(1.0, abs(fit(field))), (key, doc[key], fit(field))
# small angles: the pendulum model is -(g/l) beta, -6.13 s^-2 (Eq 7.1 with l = 1.6 m)
assert -6.3 < doc["pendulum_slope"] < -5.8, doc["pendulum_slope"]
for p, q in zip(doc["points"], slow["points"]):
    assert abs(p["acceleration"] * 0.5 - q["acceleration"] * 0.75) <= 1e-12 * max(1.0, abs(p["acceleration"])), (p, q)
PY
expect_code 1 "$inspect" accel "$dir/forage/run_0.wfs" --joint-speed 0.75
grep -q "1-joint, 1-axis" "$dir/err" || fail "accel on a wrong shape not explained: $(cat "$dir/err")"
"$sim" hydra --hydra-config all/all --train-actions 30 --evaluate-seconds 2 --thinks 2 --json >"$dir/hydra4.json"
python3 -c "import json,sys; d=json.loads(open(sys.argv[1]).read().splitlines()[-1]); assert d['hydra']['state_size'] == 16 and d['hydra']['action_size'] == 4, d['hydra']" "$dir/hydra4.json" \
  || fail "all/all should have 16 inputs and 4 actions"
expect_code 2 "$sim" hydra --hydra-config right-verge
grep -q "must be JOINTS/AXES" "$dir/err" || fail "a bad --hydra-config not explained: $(cat "$dir/err")"
expect_code 2 "$sim" hydra --hydra-config neck/rx
expect_code 2 "$sim" hydra --target bouncing
expect_code 2 "$sim" hydra --sensing-delay 1
expect_code 2 "$sim" cartpole --phantom 0.5
grep -q "phantom" "$dir/err" || fail "--phantom on cartpole not explained"
expect_code 2 "$sim" boat --mirror 2
expect_code 2 "$sim" boat --trace
expect_code 2 "$sim" boat --sensing-delay -1
expect_code 2 "$sim" boat --actuation-delay 1001
expect_code 2 "$sim" track1d --limit -0.5
expect_code 2 "$sim" boat --runs 0                       # CLI11's range checks exit 2 as well
expect_code 2 "$sim" boat --replay-capacity 0
expect_code 2 "$sim" boat --derivatives exact
expect_code 2 "$sim" boat --boat-integration implicit
expect_code 2 "$sim" boat --wire-bound 1.5
expect_code 2 "$sim" boat --wire-bound -0.1
expect_code 2 "$sim" boat --baseline-thrust-limit 0
expect_code 2 "$sim" boat --baseline-gain -1
expect_code 2 "$sim" boat --no-such-option
expect_code 0 "$sim" --help
expect_code 1 "$inspect" info                            # missing snapshot argument
# The largest snapshot SNAPSHOT.md allows (65,536 inputs) is analysed in the
# network's memory, not a replay buffer's (1.6 GB for 1,000 inputs before).
python3 - "$dir/wide.wfs" <<'PY'
import struct, sys, zlib
inputs, actions, hidden, wires = 65536, 1, 2, 2
count = hidden * inputs + hidden + wires * (actions + 1) * (hidden + 1)
body = struct.pack("<IIII", inputs, actions, hidden, wires) + struct.pack("<5d", 0.2, 0.8, 0.25, 0.01, 1e-4)
body += struct.pack("<I", 200) + bytes([1, 0, 1, 0]) + struct.pack("<5Q", 1, 0, 0, 0, 0)
body += struct.pack("<d", 0.9) + bytes(8) + struct.pack("<Q", count) + bytes(8 * count)
data = b"WFNNSNAP" + struct.pack("<II", 2, len(body)) + body
open(sys.argv[1], "wb").write(data + struct.pack("<I", zlib.crc32(data)))
PY
python3 - "$inspect" "$dir/wide.wfs" <<'PY' || fail "wirefit-inspect info on a 65,536-input snapshot"
import resource, subprocess, sys
run = subprocess.run([sys.argv[1], "info", sys.argv[2], "--json"], capture_output=True, text=True)
peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
assert run.returncode == 0, run.stderr
assert '"inputs":65536' in run.stdout, run.stdout
assert peak_mb < 1024, f"peak {peak_mb:.0f} MB"  # the network is 1 MB; a sanitizer adds its shadow
PY
# wirefit-server: bad options exit 2 naming the problem; unusable sockets or data directory exit 1.
if [ -n "$server" ]; then
  expect_code 2 "$server" --listen nonsense
  grep -q "listen" "$dir/err" || fail "bad --listen not explained: $(cat "$dir/err")"
  expect_code 2 "$server" --queue abc                  # a value CLI11 cannot convert
  expect_code 2 "$server" --listen 127.0.0.1:0 --http 127.0.0.1:99999
  expect_code 2 "$server" --listen 127.0.0.1:0 --dds 0/a*b --insecure
  grep -q "dds" "$dir/err" || fail "bad --dds not explained: $(cat "$dir/err")"
  expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --insecure --pbt-peers tcp://127.0.0.1:1
  grep -q "pbt-peers" "$dir/err" || fail "bad --pbt-peers not explained: $(cat "$dir/err")"
  expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --insecure --pbt-peers dds://0/lab --pbt-interval-ms 10
  expect_code 2 "$server" --listen "" --http "" --insecure
  grep -q "nothing to listen on" "$dir/err" || fail "no link not explained: $(cat "$dir/err")"
  expect_code 2 "$server" --listen 127.0.0.1:0 --chunk-bytes 10
  expect_code 2 "$server" --listen 127.0.0.1:0 --think-priority realtime
  expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --insecure --max-magnitude -1
  expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --insecure --quality best
  grep -q "quality" "$dir/err" || fail "a bad --quality not explained: $(cat "$dir/err")"
  expect_code 1 "$server" --listen 10.255.255.1:0 --http "" --insecure  # not an address of this machine
  touch "$dir/file"
  expect_code 1 "$server" --listen 127.0.0.1:0 --http "" --insecure --data-dir "$dir/file/sub"
  # Keys (PROTOCOL.md §8): required unless --insecure; files must be owner-only.
  expect_code 2 "$server" --listen 127.0.0.1:0 --http ""
  grep -q "no key" "$dir/err" || fail "a missing key not explained: $(cat "$dir/err")"
  if [ -n "$key" ]; then
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --key "$dir/open.key"
    grep -q "readable by group or others" "$dir/err" || fail "an open key not explained: $(cat "$dir/err")"
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --key "$key" --insecure
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --key "$key" --shared-key "$key"
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --shared-key "$key" --insecure
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --session-key "7=$key"
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --session-key "7:$key" --session-key "7:$key"
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --key "$dir/missing.key"
    expect_code 2 "$server" --listen 127.0.0.1:0 --http "" --key "$key" --signing-key "$dir/signing.key.pub"  # 0644
    grep -q "readable by group or others" "$dir/err" || fail "an open signing key not explained: $(cat "$dir/err")"
    expect_code 2 "$sim" boat --agent udp://127.0.0.1:1 --key "$key" --server-key "$dir/missing.pub"
  fi
  # A port already taken: the second server cannot bind it. --insecure is loud.
  "$server" --listen 127.0.0.1:0 --http "" --insecure >"$dir/first" 2>"$dir/first.err" &
  first=$!
  for _ in $(seq 100); do grep -q "^listening" "$dir/first" && break; sleep 0.05; done
  grep -q "INSECURE" "$dir/first.err" || fail "--insecure is not in the log: $(cat "$dir/first.err")"
  port=$(awk '/^listening/ {print $3}' "$dir/first")
  expect_code 1 "$server" --listen "127.0.0.1:$port" --http "" --insecure
  grep -q "cannot bind" "$dir/err" || fail "a taken port not explained: $(cat "$dir/err")"
  kill -TERM $first; wait $first || fail "SIGTERM should stop the server with status 0"
fi
echo "cli: 1 passed, 0 failed"
