"""The bad-input cases: one line each, ``group | argv | what the error line must say [| VAR=value ...]``.

``group`` is the command (and, after a colon, the loader the case goes through: json, npz,
ckpt, run, map).  ``argv`` is split like a shell line after ``{F}`` is replaced by the fixture
directory (:mod:`bad_input_fixtures`); every other path is relative to the case's own working
directory, which holds the scratch targets of :data:`SCRATCH`.  The third column is a regular
expression searched in the one error line.  Optional ``VAR=value`` columns set environment
variables for the case (limits lowered so a case stays small).
"""

from __future__ import annotations

#: What every case's working directory holds before it runs: name -> kind (or symlink target).
SCRATCH = {
    "real.json": "file", "real.gif": "file", "real.npz": "file", "afile": "file",
    "fifo": "fifo", "fifo.json": "fifo", "fifo.gif": "fifo", "fifo.npz": "fifo",
    "adir": "dir", "adir.json": "dir", "adir.gif": "dir",
    "link.json": "->real.json", "link.gif": "->real.gif", "dangling.json": "->missing.json", "linkdir": "->adir",
}

TABLE = r"""
# -- solve: the MDP JSON loader -------------------------------------------------------------------------------------
solve:json | solve {F}/not_json.json | not valid JSON
solve:json | solve {F}/empty.json | not valid JSON
solve:json | solve {F}/bom.json | not valid JSON
solve:json | solve {F}/latin1.json | not UTF-8
solve:json | solve {F}/list.json | expected a JSON object
solve:json | solve {F}/string.json | expected a JSON object
solve:json | solve {F}/null.json | expected a JSON object
solve:json | solve {F}/no_gamma.json | missing field.*gamma
solve:json | solve {F}/no_states.json | missing field.*states
solve:json | solve {F}/no_actions.json | missing field.*actions
solve:json | solve {F}/no_transitions.json | missing field.*transitions
solve:json | solve {F}/gamma_string.json | 'gamma' must be a number in \[0, 1\], got '0.9'
solve:json | solve {F}/gamma_nan.json | 'gamma' must be a number in \[0, 1\], got nan
solve:json | solve {F}/gamma_big.json | 'gamma' must be a number in \[0, 1\], got 1.5
solve:json | solve {F}/gamma_negative.json | 'gamma' must be a number in \[0, 1\]
solve:json | solve {F}/gamma_bool.json | 'gamma' must be a number in \[0, 1\], got True
solve:json | solve {F}/gamma_list.json | 'gamma' must be a number
solve:json | solve {F}/gamma_digits.json | has 400 digits, over the limit of 20
solve:json | solve {F}/states_empty.json | 'states' must be a non-empty list
solve:json | solve {F}/states_string.json | 'states' must be a non-empty list
solve:json | solve {F}/state_float.json | state label at position 3 must be a string or an integer, got 1.5
solve:json | solve {F}/state_null.json | state label at position 3 must be a string or an integer, got None
solve:json | solve {F}/state_list.json | state label at position 3 must be a string or an integer
solve:json | solve {F}/state_dup.json | duplicate state label 'a'
solve:json | solve {F}/state_collide.json | state labels 1 .* and '1' .* have the same text
solve:json | solve {F}/action_collide.json | action labels 0 .* and '0' .* have the same text
solve:json | solve {F}/label_digits.json | has 400 digits
solve:json | solve {F}/transitions_dict.json | 'transitions' must be a list
solve:json | solve {F}/row_short.json | transition 0 must be \[s, a, s_next, probability, reward\]
solve:json | solve {F}/row_dict.json | transition 0 must be
solve:json | solve {F}/row_unknown_state.json | unknown state label 'zz' in transition 0
solve:json | solve {F}/row_unknown_next.json | unknown state label 'zz' in transition 0
solve:json | solve {F}/row_unknown_action.json | unknown action label 'fly'
solve:json | solve {F}/row_list_label.json | unknown state label \['a'\]
solve:json | solve {F}/p_string.json | transition 0 probability must be a finite number, got '1'
solve:json | solve {F}/p_nan.json | transition 0 probability must be a finite number, got nan
solve:json | solve {F}/p_inf.json | transition 0 probability must be a finite number, got inf
solve:json | solve {F}/p_digits.json | has 400 digits
solve:json | solve {F}/p_negative.json | negative probability
solve:json | solve {F}/p_sum.json | sum to 0.5, expected 1
solve:json | solve {F}/p_bool.json | probability must be a finite number, got True
solve:json | solve {F}/r_nan.json | transition 0 reward must be a finite number, got nan
solve:json | solve {F}/r_string.json | transition 0 reward must be a finite number, got 'big'
solve:json | solve {F}/r_infinity.json | reward must be a finite number, got -inf
solve:json | solve {F}/row_dup.json | is given more than once
solve:json | solve {F}/terminal_string.json | 'terminal' must be a list
solve:json | solve {F}/terminal_unknown.json | unknown terminal state label 'Z'
solve:json | solve {F}/deep_field.json | nested too deeply
solve:json | solve {F}/deep_doc.json | nested too deeply
solve:json | solve {F}/too_many_pairs.json | states x actions \(4,000 x 4,000\) is 16,000,000, over the limit of 10,000,000
solve:json | solve {F}/good.json | over the limit of 100 bytes; set COILBOT_MAX_JSON_BYTES | COILBOT_MAX_JSON_BYTES=100
solve:json | solve {F}/good.json | COILBOT_MAX_JSON_BYTES must be a positive integer, got 'lots' | COILBOT_MAX_JSON_BYTES=lots
solve:json | solve {F}/good.json | COILBOT_MAX_JSON_BYTES must be a positive integer, got '-5' | COILBOT_MAX_JSON_BYTES=-5
solve:json | solve {F}/policy_list.json --method evaluate | 'policy' must map state labels
solve:json | solve {F}/policy_unknown_state.json --method evaluate | policy names unknown state 'zz'
solve:json | solve {F}/policy_unknown_action.json --method evaluate | policy names unknown action 'fly'
solve:json | solve {F}/policy_action_list.json --method evaluate | policy names unknown action \['go'\]
solve:json | solve {F}/policy_sum.json --method evaluate | sum to 0.5, expected 1
solve:json | solve {F}/policy_p_nan.json --method evaluate | policy probability .* must be a finite number, got nan
solve:json | solve {F}/policy_p_string.json --method evaluate | must be a finite number, got '1'
solve:json | solve {F}/policy_null.json --method evaluate | no action \(null\) for non-terminal state 'a'
solve:json | solve {F}/policy_missing.json --method evaluate | policy has no action for non-terminal state 'b'
solve:json | solve {F}/no_policy.json --method evaluate | needs a 'policy' field
solve | solve {F}/cycle.json | gamma = 1 and values still grow by 1 per sweep
solve | solve {F}/cycle.json --sweep in-place | gamma = 1 and values still grow
solve | solve {F}/cycle.json --method q-iteration | Q iteration: gamma = 1 and values still grow
solve | solve {F}/cycle.json --method q-iteration --sweep in-place | Q iteration: gamma = 1 and values still grow
solve | solve {F}/cycle.json --method modified-policy-iteration | modified policy iteration: gamma = 1 and values
solve | solve {F}/cycle.json --method policy-iteration | never reaches a terminal state
solve | solve {F}/cycle.json --method evaluate | never reaches a terminal state
solve | solve {F}/huge_rewards.json | value iteration: values became NaN or infinite at sweep 2
solve | solve {F}/huge_rewards.json --sweep in-place | value iteration: values became NaN or infinite
solve | solve {F}/huge_rewards.json --method q-iteration | Q iteration: values became NaN or infinite
solve | solve {F}/huge_rewards.json --method modified-policy-iteration | NaN or infinite
solve | solve {F}/huge_rewards.json --method policy-iteration | NaN or infinite
solve | solve {F}/huge_rewards.json --method evaluate | policy evaluation: values became NaN or infinite
solve | solve {F}/no_terminal_reachable.json | gamma = 1 but no choice of actions never reaches a terminal
solve | solve {F}/slow.json | value iteration did not converge within 5 sweeps | COILBOT_MAX_SWEEPS=5
solve | solve {F}/slow.json --method q-iteration | Q iteration did not converge within 5 sweeps | COILBOT_MAX_SWEEPS=5
solve | solve {F}/slow.json --method modified-policy-iteration | did not converge within 5 sweeps | COILBOT_MAX_SWEEPS=5
solve | solve {F}/pi_two_rounds.json --method policy-iteration | policy iteration did not converge within 1 rounds | COILBOT_MAX_SWEEPS=1
solve | solve {F}/good.json --tol 0 | threshold theta must be a positive finite number, got 0.0
solve | solve {F}/good.json --tol -1 | threshold theta must be a positive finite number
solve | solve {F}/good.json --tol nan | threshold theta must be a positive finite number, got nan
solve | solve {F}/good.json --tol inf | threshold theta must be a positive finite number, got inf
solve | solve {F}/good.json --max-iter -1 | max_iter must be a non-negative integer, got -1
solve | solve {F}/good.json --max-iter ten | Invalid value for '--max-iter'
solve | solve {F}/good.json --gamma 2 | discount gamma must be a number in \[0, 1\], got 2.0
solve | solve {F}/good.json --gamma nan | discount gamma must be a number in \[0, 1\], got nan
solve | solve {F}/good.json --method bogus | Invalid value for '--method'
solve | solve {F}/good.json --sweep sideways | Invalid value for '--sweep'
solve | solve {F}/good.json --method policy-iteration --trace | --trace is available for evaluate
solve | solve {F}/missing.json | no such file
solve | solve {F}/adir.json | is a directory, not a regular file
solve | solve {F}/fifo.json | is a FIFO, not a regular file
solve | solve | Missing argument 'file'
# -- solve: the MDP NPZ loader --------------------------------------------------------------------------------------
solve:npz | solve {F}/garbage.npz | not a readable NPZ file
solve:npz | solve {F}/empty.npz | not a readable NPZ file
solve:npz | solve {F}/json_text.npz | not a readable NPZ file
solve:npz | solve {F}/no_p.npz | missing array\(s\) p
solve:npz | solve {F}/gamma_pair.npz | array 'gamma' must be a single number, got an array of shape \(2,\)
solve:npz | solve {F}/gamma_text.npz | array 'gamma' must be a single number, got an array of shape \(\) and dtype <U3
solve:npz | solve {F}/gamma_nan.npz | array 'gamma' must be a number in \[0, 1\], got nan
solve:npz | solve {F}/gamma_big.npz | array 'gamma' must be a number in \[0, 1\], got 2.0
solve:npz | solve {F}/n_states_text.npz | array 'n_states' must be a single number
solve:npz | solve {F}/n_states_float.npz | array 'n_states' must be a positive integer, got 3.5
solve:npz | solve {F}/n_states_zero.npz | array 'n_states' must be a positive integer, got 0
solve:npz | solve {F}/n_states_negative.npz | array 'n_states' must be a positive integer, got -3
solve:npz | solve {F}/n_states_huge.npz | over the limit of 10,000,000 state-action pairs
solve:npz | solve {F}/n_actions_huge.npz | over the limit of 10,000,000 state-action pairs
solve:npz | solve {F}/n_states_array.npz | array 'n_states' must be a single number, got an array of shape \(2,\)
solve:npz | solve {F}/p_text.npz | array 'p' must hold numbers, got dtype <U1
solve:npz | solve {F}/p_complex.npz | array 'p' must hold numbers, got dtype complex128
solve:npz | solve {F}/p_negative.npz | negative probability
solve:npz | solve {F}/p_sum.npz | sum to 0.5, expected 1
solve:npz | solve {F}/p_nan.npz | probabilities and rewards must be finite
solve:npz | solve {F}/r_inf.npz | probabilities and rewards must be finite
solve:npz | solve {F}/s_float.npz | array 's' must hold integers, got dtype float64
solve:npz | solve {F}/s_bool.npz | array 's' must hold integers, got dtype bool
solve:npz | solve {F}/s_2d.npz | array 's' must be one-dimensional, got shape \(2, 2\)
solve:npz | solve {F}/s_out_of_range.npz | state index 7 of transition 3 is outside 0..2
solve:npz | solve {F}/a_negative.npz | action index -1 of transition 3 is outside 0..1
solve:npz | solve {F}/lengths.npz | must have equal lengths
solve:npz | solve {F}/duplicate.npz | is given more than once
solve:npz | solve {F}/terminal_out_of_range.npz | terminal state index 9 is outside 0..2
solve:npz | solve {F}/header_bomb.npz | size its array headers declare is 4,000,000,\d+, over the limit
solve:npz | solve {F}/object_member.npz | holds Python objects, which would need pickle
solve:npz | solve {F}/text_member.npz | not a readable NPZ file
solve:npz | solve {F}/zeros.npz | uncompressed size of its members is 8,000,128, over the limit of 1,000,000 | COILBOT_MAX_NPZ_BYTES=1000000
solve:npz | solve {F}/good.npz | its size is [\d,]+, over the limit of 10 bytes | COILBOT_MAX_NPZ_BYTES=10
solve:npz | solve {F}/missing.npz | no such file
solve:npz | solve {F}/fifo.npz | is a FIFO, not a regular file
# -- mdp: writing an MDP ---------------------------------------------------------------------------------------------
mdp | mdp waypoint --board 2 --out fifo.json | --out fifo.json exists and is a FIFO, not a regular file
mdp | mdp waypoint --board 2 --out link.json | --out link.json exists and is a symlink, not a regular file
mdp | mdp waypoint --board 2 --out dangling.json | --out dangling.json exists and is a symlink
mdp | mdp waypoint --board 2 --out adir.json | --out 'adir.json' is a directory; name a .json or .npz file
mdp | mdp waypoint --board 2 --out fifo.npz | --out fifo.npz exists and is a FIFO
mdp | mdp waypoint --board 2 --out missing/x.json | directory missing does not exist; create it first
mdp | mdp waypoint --board 2 --out afile/x.json | afile is not a directory
mdp | mdp waypoint --board 2 --out /proc/coilbot-test.json | cannot create files in /proc
mdp | mdp waypoint --board 2 --out x.txt | --out must name a .json or .npz file, got 'x.txt'
mdp | mdp waypoint --board 2 --out x | --out must name a .json or .npz file
mdp | mdp waypoint --board 1000000 --out x.json | --board is 1,000,000, over the limit of 64 coils per side
mdp | mdp lattice --board 1000000 --out x.json | --board is 1,000,000, over the limit of 64
mdp | mdp physics --board 1000000 --out x.json | --board is 1,000,000, over the limit of 64
mdp | mdp waypoint --board 0 --out x.json | --board must be a positive integer, got 0
mdp | mdp waypoint --board -3 --out x.json | --board must be a positive integer, got -3
mdp | mdp waypoint --board 2.5 --out x.json | Invalid value for '--board'
mdp | mdp waypoint --board 3 --out x.json | over the limit of 2 coils per side | COILBOT_MAX_BOARD=2
mdp | mdp waypoint --board 2 --gamma nan --out x.json | gamma must be a number in \[0, 1\], got nan
mdp | mdp waypoint --board 2 --gamma 2 --out x.json | gamma must be a number in \[0, 1\], got 2.0
mdp | mdp waypoint --board 2 --gamma -1 --out x.json | gamma must be a number in \[0, 1\]
mdp | mdp waypoint --board 2 --step-reward nan --out x.json | step_reward must be a finite number, got nan
mdp | mdp waypoint --board 2 --step-reward inf --out x.json | step_reward must be a finite number, got inf
mdp | mdp lattice --board 2 --step-reward -inf --out x.json | step_reward must be a finite number, got -inf
mdp | mdp waypoint --board 2 --obstacle 9999 --out x.json | obstacle must be an integer in 1..13, got 9999
mdp | mdp waypoint --board 2 --obstacle abc --out x.json | waypoint obstacles are paper state numbers, got 'abc'
mdp | mdp lattice --board 2 --obstacle 1 --out x.json | obstacle must be a lattice point 'r,c' or \(r, c\), got '1'
mdp | mdp lattice --board 2 --obstacle 1,2,3 --out x.json | obstacle must be a lattice point 'r,c' or \(r, c\), got '1,2,3'
mdp | mdp lattice --board 2 --obstacle 99,99 --out x.json | obstacle \(99, 99\) is off the 5x5 lattice
mdp | mdp physics --board 2 --case stochastic --out x.json | --case does not apply to the physics MDP
mdp | mdp waypoint --board 2 --rollouts 3 --out x.json | --rollouts, --seed and --rig apply to the physics MDP only
mdp | mdp lattice --board 2 --seed 3 --out x.json | --rollouts, --seed and --rig apply to the physics MDP only
mdp | mdp physics --board 2 --rollouts 0 --out x.json | rollouts must be a positive integer, got 0
mdp | mdp physics --board 2 --rollouts -1 --out x.json | rollouts must be a positive integer, got -1
mdp | mdp physics --board 2 --rollouts 1000000000 --out x.json | rollouts is 1,000,000,000, over the limit of 100,000
mdp | mdp physics --board 2 --rollouts 1 --seed -1 --out x.json | seed must be a non-negative integer, got -1
mdp | mdp maze --out x.json | Invalid value for 'kind'.*'maze' is not one of
mdp | mdp waypoint --case wobbly --out x.json | Invalid value for '--case'
mdp | mdp waypoint | Missing option '--out'
# -- plan ----------------------------------------------------------------------------------------------------------
plan | plan --board 0 | --board must be a positive integer, got 0
plan | plan --board -2 | --board must be a positive integer, got -2
plan | plan --board 1000000 | --board is 1,000,000, over the limit of 64 coils per side
plan | plan --board 4 --start 0 | must be an integer in 1..41, got 0
plan | plan --board 4 --start 99999 | must be an integer in 1..41, got 99999
plan | plan --board 4 --goal -5 | must be an integer in 1..41, got -5
plan | plan --board 4 --obstacle 99999 | obstacle must be an integer in 1..41, got 99999
plan | plan --board 4 --start 1 --goal 41 --obstacle 1 | start 1 is an obstacle
plan | plan --board 4 --start 1 --goal 41 --obstacle 41 | goal 41 is also an obstacle
plan | plan --cost cheapest | Invalid value for '--cost'
plan | plan --start x | Invalid value for '--start'
plan | plan --board 4 --robot 1 | --robot takes START:GOAL
plan | plan --board 4 --robot a:b | --robot takes START:GOAL
plan | plan --board 4 --robot 1:2:3 | --robot takes START:GOAL
plan | plan --board 4 --robot 1:41 --start 1 | give robots either with --start/--goal
plan | plan --board 4 --separation 2 --robot 1:41 --robot 0:40 | start of robot 1 0 is not a node
plan | plan --board 4 --robot 1:41 --robot 5:37 --separation nan | separation must be a finite number of lattice units >= 0, got nan
plan | plan --board 4 --robot 1:41 --robot 5:37 --separation -1 | separation must be a finite number of lattice units >= 0, got -1.0
plan | plan --board 4 --robot 1:41 --robot 5:37 --time-limit nan | --time-limit must be a positive finite number \(s\), got nan
plan | plan --board 4 --robot 1:41 --robot 5:37 --time-limit 0 | --time-limit must be a positive finite number \(s\), got 0.0
plan | plan --objective fastest | Invalid value for '--objective'
plan | plan --planner magic | Invalid value for '--planner'
# -- learn -----------------------------------------------------------------------------------------------------------
learn | learn --algo sarsa | give exactly one of --board N \(or --board-file FILE\), --env GYMNASIUM_ID or --mdp FILE
learn | learn --algo sarsa --board 2 --env CliffWalking-v1 | give exactly one of
learn | learn --algo sarsa --board 2 --mdp {F}/good.json | give exactly one of
learn | learn --algo bogus --board 2 | Invalid value for '--algo'
learn | learn --board 2 | Missing option '--algo'
learn | learn --algo sarsa --board 0 | --board must be a positive integer, got 0
learn | learn --algo sarsa --board 1000000 | --board is 1,000,000, over the limit of 64
learn | learn --algo sarsa --board 2 --episodes 0 | --episodes must be a positive integer, got 0
learn | learn --algo sarsa --board 2 --episodes -1 | --episodes must be a positive integer, got -1
learn | learn --algo sarsa --board 2 --episodes 100000000000 | --episodes is 100,000,000,000, over the limit of 10,000,000
learn | learn --algo sarsa --board 2 --episodes 11 | --episodes is 11, over the limit of 10 episodes | COILBOT_MAX_EPISODES=10
learn | learn --algo sarsa --board 2 --seeds 0 | --seeds must be a positive integer, got 0
learn | learn --algo sarsa --board 2 --seeds 100000000 | --seeds is 100,000,000, over the limit of 10,000
learn | learn --algo sarsa --board 2 --seed -1 | --seed must be a non-negative integer, got -1
learn | learn --algo sarsa --board 2 --alpha nan | --alpha must be a number in \[0, 1\], got nan
learn | learn --algo sarsa --board 2 --alpha 2 | --alpha must be a number in \[0, 1\], got 2.0
learn | learn --algo sarsa --board 2 --alpha -0.5 | --alpha must be a number in \[0, 1\]
learn | learn --algo sarsa --board 2 --epsilon nan | --epsilon must be a number in \[0, 1\], got nan
learn | learn --algo sarsa --board 2 --epsilon 1.5 | --epsilon must be a number in \[0, 1\], got 1.5
learn | learn --algo q-learning --board 2 --epsilon -1 | --epsilon must be a number in \[0, 1\]
learn | learn --algo sarsa --board 2 --max-steps 0 | max_steps must be a positive integer, got 0
learn | learn --algo sarsa --board 2 --max-steps -7 | max_steps must be a positive integer, got -7
learn | learn --algo sarsa --board 2 --step-reward nan | step_reward must be a finite number, got nan
learn | learn --algo sarsa --env CliffWalking-v1 --step-reward -1 | --step-reward applies to --board only
learn | learn --algo mc-es --board 2 --alpha 0.1 | mc-es averages returns and takes no step size
learn | learn --algo mc-es --board 2 --epsilon 0.1 | mc-es explores by its random starts
learn | learn --algo mc-soft --board 2 --alpha 0.1 | takes no step size
learn | learn --algo sarsa --env NoSuchEnv-v0 | cannot make Gymnasium environment 'NoSuchEnv-v0'
learn | learn --algo sarsa --env Pendulum-v1 | tabular learners need Discrete observation and action spaces
learn | learn --algo sarsa --board 2 --case wobbly | Invalid value for '--case'
learn:json | learn --algo sarsa --mdp {F}/missing.json | no such file
learn:json | learn --algo sarsa --mdp {F}/fifo.json | is a FIFO
learn:json | learn --algo sarsa --mdp {F}/state_collide.json | have the same text '1'
learn:json | learn --algo sarsa --mdp {F}/label_digits.json | has 400 digits
learn:json | learn --algo sarsa --mdp {F}/deep_doc.json | nested too deeply
learn:json | learn --algo q-learning --mdp {F}/huge_rewards.json --episodes 5 --max-steps 5 | learned Q holds NaN or infinite values
learn:npz | learn --algo sarsa --mdp {F}/header_bomb.npz | over the limit
learn:npz | learn --algo sarsa --mdp {F}/gamma_pair.npz | must be a single number
# -- simulate --------------------------------------------------------------------------------------------------------
simulate | simulate --out x.gif | --path needs at least two states
simulate | simulate --path 138 --out x.gif | --path needs at least two states, got \[138\]
simulate | simulate --path 138 a --out x.gif | --path states must be integers .*, got 'a'
simulate | simulate --path 138 1 --out x.gif | --path 138 -> 1 is not one diagonal move; from 138 one move reaches 126 \(NW\), 127 \(NE\), 149 \(SW\), 150 \(SE\)
simulate | simulate --path 138 0 --out x.gif | waypoint state must be an integer in 1..265, got 0
simulate | simulate --path 138 99999 --out x.gif | waypoint state must be an integer in 1..265, got 99999
simulate | simulate --path 138 149 --bogus --out x.gif | No such option: --bogus
simulate | simulate --path 138 149 --out x.png | --out must name a .gif file, got 'x.png'
simulate | simulate --path 138 149 --out fifo.gif | --out fifo.gif exists and is a FIFO
simulate | simulate --path 138 149 --out link.gif | --out link.gif exists and is a symlink
simulate | simulate --path 138 149 --out adir.gif | --out 'adir.gif' is a directory; name a .gif file
simulate | simulate --path 138 149 --out missing/x.gif | directory missing does not exist
simulate | simulate --path 138 149 --out afile/x.gif | afile is not a directory
simulate | simulate --path 138 149 --out /proc/coilbot-test.gif | cannot create files in /proc
simulate | simulate --path 138 149 --speed 0 --out x.gif | --speed must be a positive finite number, got 0.0
simulate | simulate --path 138 149 --speed -2 --out x.gif | --speed must be a positive finite number
simulate | simulate --path 138 149 --speed nan --out x.gif | --speed must be a positive finite number, got nan
simulate | simulate --path 138 149 --speed 0.001 --out x.gif | would render 11,\d\d\d frames .* over the limit of 5,000
simulate | simulate --path 138 149 --fps 1000000 --out x.gif | would render 570,\d\d\d frames
simulate | simulate --path 138 149 --out x.gif | over the limit of 3; raise --speed or lower --fps | COILBOT_MAX_FRAMES=3
simulate | simulate --path 138 149 --fps 0 --out x.gif | --fps must be a positive integer, got 0
simulate | simulate --path 138 149 --fps -5 --out x.gif | --fps must be a positive integer, got -5
simulate | simulate --path 138 149 --noise loud --out x.gif | --noise must be one of 'nominal', 'none', got 'loud'
simulate | simulate --path 138 149 --seed -1 --out x.gif | --seed must be a non-negative integer, got -1
simulate | simulate --board 0 --path 1 2 --out x.gif | --board must be a positive integer, got 0
simulate | simulate --board 1000000 --path 1 2 --out x.gif | --board is 1,000,000, over the limit of 64
simulate | simulate --path 138 149 | Missing option '--out'
# -- train-dqn: options ----------------------------------------------------------------------------------------------
train-dqn | train-dqn --out r --steps 0 | --steps must be a positive integer, got 0
train-dqn | train-dqn --out r --steps -5 --env coilbot/Lattice-v0 | --steps must be a positive integer, got -5
train-dqn | train-dqn --out r --board 0 | --board must be a positive integer, got 0
train-dqn | train-dqn --out r --board 1000000 | --board is 1,000,000, over the limit of 64
train-dqn | train-dqn --out r --goal a,b | --goal must be 2 comma-separated integers .*, got 'a,b'
train-dqn | train-dqn --out r --goal 1,2,3 | --goal must be 2 comma-separated integers
train-dqn | train-dqn --out r --goal , | --goal must be 2 comma-separated integers
train-dqn | train-dqn --out r --env coilbot/Lattice-v0 --board 2 --goal 99,99 | goal \(99, 99\) is off the 5x5 lattice
train-dqn | train-dqn --out r --start x,y | --start must be 2 comma-separated integers
train-dqn | train-dqn --out r --env Pendulum-v1 | DQN needs an env with discrete actions; Pendulum-v1
train-dqn | train-dqn --out r --env NoSuchEnv-v9 | cannot make env 'NoSuchEnv-v9'
train-dqn | train-dqn --out r --env coilbot/Lattice-v0 --case wobbly | case must be one of 'deterministic', 'stochastic'
train-dqn | train-dqn --out r --variant rainbow | unknown DQN variant 'rainbow'
train-dqn | train-dqn --out r --variant lecture --env coilbot/Pixels-v0 | the lecture DQN needs a tabular env
train-dqn | train-dqn --out r --variant lecture --env coilbot/Lattice-v0 --steps 0 | --steps must be a positive integer
train-dqn | train-dqn --out r --variant lecture --env coilbot/Lattice-v0 --seed -1 | --seed must be a non-negative
train-dqn | train-dqn --out r --seed -1 | DQN config seed must be a non-negative integer, got -1
train-dqn | train-dqn --out r --stop-success 2 | stop_success must be a number in \[0, 1\], got 2.0
train-dqn | train-dqn --out r --stop-success nan | stop_success must be a number in \[0, 1\], got nan
train-dqn | train-dqn --out r --eval-every 0 | eval_every must be a positive integer, got 0
train-dqn | train-dqn --out r --target-update -1 | target_update must be a positive integer, got -1
train-dqn | train-dqn --out r --train-freq 0 | train_freq must be a positive integer, got 0
train-dqn | train-dqn --out r --checkpoint-every 0 | checkpoint_every must be a positive integer, got 0
train-dqn | train-dqn --out r --checkpoint-every -50 | checkpoint_every must be a positive integer, got -50
train-dqn | train-dqn --out r --her 1 | her \(hindsight fraction\) must be a number in \[0, 1\), got 1.0
train-dqn | train-dqn --out r --her nan | her \(hindsight fraction\) must be a number in \[0, 1\), got nan
train-dqn | train-dqn --out r --her 0.5 --env coilbot/Lattice-v0 --board 2 | her > 0 needs a goal env
train-dqn | train-dqn --out r --augment --env coilbot/Lattice-v0 --board 2 | augment=True needs an env with symmetries
train-dqn | train-dqn --out r --steps 1000000000000000 | total_steps must be a positive integer <= 1,000,000,000,000
train-dqn | train-dqn --out fifo | --out fifo exists and is a FIFO, not a directory
train-dqn | train-dqn --out afile | --out afile exists and is a regular file, not a directory
train-dqn | train-dqn --out afile/run | afile is not a directory
train-dqn | train-dqn --out /proc/coilbot-run | cannot create files in /proc
train-dqn | train-dqn --out adir --resume | --resume needs a run in adir \(its 'checkpoint' file\)
train-dqn | train-dqn --out missing --resume | --resume needs a run in missing \(its 'checkpoint' file\)
train-dqn | train-dqn --steps 10 | Missing option '--out'
# -- train-dqn --config: the DQN config loader -----------------------------------------------------------------------
train-dqn:ckpt | train-dqn --out r --config {F}/missing.json | no such file
train-dqn:ckpt | train-dqn --out r --config {F}/fifo.json | is a FIFO
train-dqn:ckpt | train-dqn --out r --config {F}/not_json.json | not valid JSON
train-dqn:ckpt | train-dqn --out r --config {F}/list.json | expected a JSON object
train-dqn:ckpt | train-dqn --out r --config {F}/deep_doc.json | nested too deeply
train-dqn:ckpt | train-dqn --out r --config {F}/latin1.json | not UTF-8
train-dqn:ckpt | train-dqn --out r --config {F}/good.json | --config .*good.json: unknown key 'name'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_lr_nan | lr \(learning rate\) must be a number in \(0, 1\], got nan
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_lr_text/config.json | lr must be a number, got 'fast'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_threads | threads is 100,000, over the limit of 64 threads
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_negative_steps | total_steps must be a positive integer, got -5
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_double_text | double must be true or false, got 'yes'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_unknown_key | unknown key 'learning_rate'; did you mean 'learning_starts'\?
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_config_digits | has 400 digits
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_no_config_key | has 'meta' but no 'config'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_config_not_object | 'config' and 'meta' must be JSON objects
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_meta_list | 'config' and 'meta' must be JSON objects
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_env_kwargs_list | env_kwargs must be a table, got \[1\]
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_pendulum | discrete actions
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_unknown_env | cannot make env 'NoSuchEnv-v3'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_env_kwarg | unexpected keyword argument 'bogus'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_env_board | over the limit of 64 coils per side
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_env_board_text | must be a positive integer, got 'two'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_config_dir | no config.json|is a directory
train-dqn:run | train-dqn --out r --config {F}/run_pointer_garbage | checkpoint pointer .* must hold a name like 'ckpt-000050000'
train-dqn:run | train-dqn --out r --config {F}/run_pointer_missing_dir | names ckpt-000999999, which is not a directory
# -- train-dqn --resume: the run / train-state loader (the run directory is a scratch copy) ---------------------------
train-dqn:run | train-dqn --resume --out COPY:run_pointer_garbage --env coilbot/Lattice-v0 --board 2 --steps 90 | must hold a name like 'ckpt-000050000'
train-dqn:run | train-dqn --resume --out COPY:run_pointer_missing_dir --env coilbot/Lattice-v0 --board 2 --steps 90 | which is not a directory
train-dqn:run | train-dqn --resume --out COPY:run_pointer_fifo --env coilbot/Lattice-v0 --board 2 --steps 90 | is a FIFO
train-dqn:run | train-dqn --resume --out COPY:run_state_garbage --env coilbot/Lattice-v0 --board 2 --steps 90 | is not a readable train state
train-dqn:run | train-dqn --resume --out COPY:run_state_truncated --env coilbot/Lattice-v0 --board 2 --steps 90 | is not a readable train state
train-dqn:run | train-dqn --resume --out COPY:run_state_missing --env coilbot/Lattice-v0 --board 2 --steps 90 | --resume needs .*train_state.pt
train-dqn:run | train-dqn --resume --out COPY:run_state_foreign --env coilbot/Lattice-v0 --board 2 --steps 90 | is not a train state: it needs the keys
train-dqn:run | train-dqn --resume --out COPY:run_state_other_net --env coilbot/Lattice-v0 --board 2 --steps 90 | does not fit this run's networks
train-dqn:run | train-dqn --resume --out COPY:run_state_rng --env coilbot/Lattice-v0 --board 2 --steps 90 | does not fit this run's networks
train-dqn:run | train-dqn --resume --out COPY:run_state_step_text --env coilbot/Lattice-v0 --board 2 --steps 90 | step must be a non-negative integer, got 'sixty'
train-dqn:run | train-dqn --resume --out COPY:run_inconsistent --env coilbot/Lattice-v0 --board 2 --steps 90 | is inconsistent: config.json is at step 60, train_state.pt at step 30
train-dqn:run | train-dqn --resume --out COPY:run_log_garbage --env coilbot/Lattice-v0 --board 2 --steps 90 | training log .* must start with the header
train-dqn:run | train-dqn --resume --out COPY:run_log_number --env coilbot/Lattice-v0 --board 2 --steps 90 | training log .*line 2: expected 6 numbers, got '30,2,zero
# -- evaluate: the checkpoint loader ---------------------------------------------------------------------------------
evaluate:ckpt | evaluate {F}/missing_dir | no such checkpoint directory
evaluate:ckpt | evaluate adir | no config.json
evaluate:ckpt | evaluate {F}/ckpt_empty | no config.json
evaluate:ckpt | evaluate {F}/ckpt_no_model | is not a DQN checkpoint
evaluate:ckpt | evaluate {F}/ckpt_model_truncated --episodes 1 | model.safetensors is not a readable safetensors file
evaluate:ckpt | evaluate {F}/ckpt_model_garbage --episodes 1 | model.safetensors is not a readable safetensors file
evaluate:ckpt | evaluate {F}/ckpt_model_empty --episodes 1 | model.safetensors is not a readable safetensors file
evaluate:ckpt | evaluate {F}/ckpt_model_huge_header --episodes 1 | model.safetensors is not a readable safetensors file
evaluate:ckpt | evaluate {F}/ckpt_model_dir --episodes 1 | is not a DQN checkpoint
evaluate:ckpt | evaluate {F}/ckpt_config_invalid | not valid JSON
evaluate:ckpt | evaluate {F}/ckpt_config_list --episodes 1 | expected a JSON object
evaluate:ckpt | evaluate {F}/ckpt_config_string --episodes 1 | expected a JSON object
evaluate:ckpt | evaluate {F}/ckpt_config_latin1 | not UTF-8
evaluate:ckpt | evaluate {F}/ckpt_config_deep | nested too deeply
evaluate:ckpt | evaluate {F}/ckpt_config_digits | has 400 digits
evaluate:ckpt | evaluate {F}/ckpt_config_dir | no config.json
evaluate:ckpt | evaluate {F}/ckpt_no_config_key --episodes 1 | has 'meta' but no 'config'
evaluate:ckpt | evaluate {F}/ckpt_config_not_object --episodes 1 | must be JSON objects
evaluate:ckpt | evaluate {F}/ckpt_meta_list --episodes 1 | must be JSON objects
evaluate:ckpt | evaluate {F}/ckpt_unknown_key --episodes 1 | unknown key 'learning_rate'; did you mean 'learning_starts'\?
evaluate:ckpt | evaluate {F}/ckpt_other_env --episodes 1 | does not match the network its config.json describes
evaluate:ckpt | evaluate {F}/ckpt_pendulum --episodes 1 | DQN needs an env with discrete actions
evaluate:ckpt | evaluate {F}/ckpt_unknown_env --episodes 1 | cannot make env 'NoSuchEnv-v3'
evaluate:ckpt | evaluate {F}/ckpt_env_kwarg --episodes 1 | unexpected keyword argument 'bogus'
evaluate:ckpt | evaluate {F}/ckpt_env_board --episodes 1 | over the limit of 64 coils per side
evaluate:ckpt | evaluate {F}/ckpt_env_board_text --episodes 1 | got 'two'
evaluate:ckpt | evaluate {F}/ckpt_env_kwargs_list --episodes 1 | env_kwargs must be a table, got \[1\]
evaluate:ckpt | evaluate {F}/ckpt_hidden_shape --episodes 1 | does not match the network its config.json describes: .*size mismatch
evaluate:ckpt | evaluate {F}/ckpt_hidden_layers --episodes 1 | does not match the network its config.json describes
evaluate:ckpt | evaluate {F}/ckpt_dueling --episodes 1 | does not match the network its config.json describes
evaluate:ckpt | evaluate {F}/ckpt_lr_nan --episodes 1 | lr \(learning rate\) must be a number in \(0, 1\], got nan
evaluate:ckpt | evaluate {F}/ckpt_lr_text --episodes 1 | got 'fast'
evaluate:ckpt | evaluate {F}/ckpt_threads --episodes 1 | threads is 100,000, over the limit of 64 threads
evaluate:ckpt | evaluate {F}/ckpt_negative_steps --episodes 1 | total_steps must be a positive integer, got -5
evaluate:ckpt | evaluate {F}/ckpt_double_text --episodes 1 | double must be true or false
evaluate:ckpt | evaluate {F}/ckpt_lecture_no_npz --episodes 1 | lecture.npz: no such file
evaluate:ckpt | evaluate {F}/ckpt_good/config.json --episodes 0 | --episodes must be a positive integer, got 0
evaluate:ckpt | evaluate {F}/ckpt_good --episodes -1 | --episodes must be a positive integer, got -1
evaluate:ckpt | evaluate {F}/ckpt_good --episodes 100000000000 | --episodes is 100,000,000,000, over the limit
evaluate:ckpt | evaluate {F}/ckpt_good --seed -1 | --seed must be a non-negative integer, got -1
evaluate:ckpt | evaluate {F}/ckpt_good --episodes many | Invalid value for '--episodes'
evaluate:run | evaluate {F}/run_pointer_garbage | must hold a name like 'ckpt-000050000'
evaluate:run | evaluate {F}/run_pointer_missing_dir | which is not a directory
evaluate:run | evaluate {F}/run_pointer_fifo | is a FIFO
evaluate:run | evaluate fifo | no config.json
evaluate | evaluate | Missing argument 'checkpoint'
# -- run ---------------------------------------------------------------------------------------------------------------
run | run --max-steps 0 | --max-steps must be a positive integer, got 0
run | run --max-steps -1 | --max-steps must be a positive integer, got -1
run | run --size 0 | --board must be a positive integer, got 0 \(note: run --size N is deprecated, write --board N
run | run --size 1000000 | --board is 1,000,000, over the limit of 64 .*\(note: run --size N is deprecated
run:map | run --board 5 --map {F}/good.toml | --map .*good.toml is for a 2x2 board, but the board is 5x5; pass --board 2
run | run --start 0 | must be an integer in 1..265, got 0
run | run --goal 99999 | must be an integer in 1..265, got 99999
run | run --seed -1 | --seed must be a non-negative integer, got -1
run | run --policy missing.json | --policy must be 'dp', a DQN checkpoint directory or a JSON policy file, got 'missing.json'
run | run --policy adir | adir is not a DQN checkpoint \(expected config.json and model.safetensors in it\)
run | run --policy fifo | is a FIFO, not a regular file
run | run --policy {F}/not_json.json | not valid JSON
run | run --policy {F}/latin1.json | not UTF-8
run | run --policy {F}/run_policy_deep.json | nested too deeply
run | run --policy {F}/run_policy_digits.json | has 400 digits
run | run --policy {F}/run_policy_list.json | must hold \{state: action\}
run | run --policy {F}/run_policy_unknown_states.json | the policy names none of the waypoint states 1..265
run | run --policy {F}/run_policy_bad_action.json | policy action for state 1 must be one of 'NE', 'SE', 'SW', 'NW', 'STAY', got 'UP'
run | run --policy {F}/run_policy_probs_text.json | policy probability of 'NE' in state 1 must be a number in \[0, 1\], got 'most'
run | run --policy {F}/run_policy_probs_empty.json | the policy gives no action probabilities for state 1
run | run --log fifo | --log fifo exists and is a FIFO, not a directory
run | run --log afile | --log afile exists and is a regular file, not a directory
run | run --log afile/sub | afile is not a directory
run | run --log /proc/coilbot-log | cannot create files in /proc
run | run --camera 0 | --camera sim shows the simulated robot
run | run --port socket://127.0.0.1:1 | --camera sim shows the simulated robot
run | run --port socket://127.0.0.1:1 --camera 0 | a real camera needs --intrinsics
run | run --port socket://127.0.0.1:1 --camera 0 --intrinsics {F}/missing.json | no such file
run | run --port socket://127.0.0.1:1 --camera 0 --intrinsics {F}/intrinsics_list.json | need a JSON object with 'K'
run | run --port socket://127.0.0.1:1 --camera 0 --intrinsics {F}/intrinsics_no_k.json | need a JSON object with 'K'
run | run --port socket://127.0.0.1:1 --camera 0 --intrinsics {F}/intrinsics_k_shape.json | need a JSON object with 'K'
run | run --port socket://127.0.0.1:1 --camera 0 --intrinsics {F}/intrinsics_k_nan.json | 'K' and 'dist' must be finite
run | run --port socket://127.0.0.1:1 --camera 0 --intrinsics {F}/intrinsics_k_text.json | need a JSON object with 'K'
run:map | run --map {F}/good.toml | --map .*good.toml is for a 2x2 board, but the board is 11x11; pass --board 2
run:map | run --map {F}/n_huge.toml | a 30000x30000 board needs 900,000,000 coils
run:map | run --map {F}/latin1.toml | not UTF-8
run:map | run --map {F}/fifo.toml | is a FIFO
run:map | run --map {F}/missing.toml | no such file
run:map | run --map 9x9 | no shipped board map '9x9'
# -- hw check ------------------------------------------------------------------------------------------------------------
hw check | hw check --port missing-tty | cannot open serial port missing-tty
hw check | hw check --port afile | cannot open serial port afile
hw check | hw check --port fifo | cannot open serial port fifo
hw check | hw check --port socket://127.0.0.1:1 | cannot open serial port socket://127.0.0.1:1
hw check | hw check --port socket://127.0.0.1:99999 | cannot open serial port
hw check | hw check --port socket://no-such-host | cannot open serial port
hw check | hw check --port afile --current nan | --current must be a number of amperes in \(0, 1.0\].*got nan
hw check | hw check --port afile --current inf | --current must be a number of amperes .*got inf
hw check | hw check --port afile --current 0 | --current must be a number of amperes .*got 0.0
hw check | hw check --port afile --current -0.5 | --current must be a number of amperes .*got -0.5
hw check | hw check --port afile --current 2 | --current must be a number of amperes in \(0, 1.0\]
hw check | hw check --port afile --current 0.0001 | rounds to duty 0 of 4095
hw check | hw check --port afile --current lots | Invalid value for '--current'
hw check | hw check | Missing option '--port'
hw check:map | hw check --port afile --map {F}/n_huge.toml | a 30000x30000 board needs 900,000,000 coils
hw check:map | hw check --port afile --map {F}/latin1.toml | not UTF-8
hw check:map | hw check --port afile --map {F}/coil_limit_50A.toml | max_coil_current = 50.0 A is over the 1.0 A
hw check:map | hw check --port afile --map {F}/fifo.toml | is a FIFO
hw check:map | hw check --port afile --map 12x12 | no shipped board map '12x12'
# -- hw virtual ------------------------------------------------------------------------------------------------------------
hw virtual | hw virtual --port 70000 --duration 0.01 | --listen must be an integer in 0..65535, got 70000.*hw virtual --port N is deprecated
hw virtual | hw virtual --port -1 --duration 0.01 | --listen must be an integer in 0..65535, got -1
hw virtual | hw virtual --port http --duration 0.01 | Invalid value for '--port'
hw virtual | hw virtual --duration 0 | --duration must be a positive finite number \(s\), got 0.0
hw virtual | hw virtual --duration -1 | --duration must be a positive finite number
hw virtual | hw virtual --duration nan | --duration must be a positive finite number \(s\), got nan
hw virtual | hw virtual --duration inf | --duration must be a positive finite number \(s\), got inf
hw virtual | hw virtual --link link.json --duration 0.01 | --link link.json already exists \(a symlink\)
hw virtual | hw virtual --link dangling.json --duration 0.01 | --link dangling.json already exists \(a symlink\)
hw virtual | hw virtual --link linkdir --duration 0.01 | --link linkdir already exists \(a symlink\)
hw virtual | hw virtual --link afile --duration 0.01 | --link afile already exists \(a file\)
hw virtual | hw virtual --link adir --duration 0.01 | --link adir already exists \(a directory\)
hw virtual | hw virtual --link fifo --duration 0.01 | --link fifo already exists
hw virtual | hw virtual --link missing/tty --duration 0.01 | directory missing does not exist
hw virtual | hw virtual --link afile/tty --duration 0.01 | afile is not a directory
hw virtual | hw virtual --link /proc/coilbot-tty --duration 0.01 | cannot create files in /proc
hw virtual:map | hw virtual --map {F}/latin1.toml --duration 0.01 | board map file .*latin1.toml is not UTF-8 text
hw virtual:map | hw virtual --map {F}/not_toml.toml --duration 0.01 | is not valid TOML
hw virtual:map | hw virtual --map {F}/n_huge.toml --duration 0.01 | a 30000x30000 board needs 900,000,000 coils, but the firmware drives at most 8 units
hw virtual:map | hw virtual --map {F}/n_digits.toml --duration 0.01 | needs .* coils, but the firmware drives at most
hw virtual:map | hw virtual --map {F}/n_zero.toml --duration 0.01 | rows must be a positive integer, got 0
hw virtual:map | hw virtual --map {F}/n_string.toml --duration 0.01 | rows must be a positive integer, got '2'
hw virtual:map | hw virtual --map {F}/n_float.toml --duration 0.01 | rows must be a positive integer, got 2.0
hw virtual:map | hw virtual --map {F}/no_n.toml --duration 0.01 | needs 'n' \(coils per side\) or 'rows' and 'cols'
hw virtual:map | hw virtual --map {F}/no_units.toml --duration 0.01 | missing key\(s\) 'units'
hw virtual:map | hw virtual --map {F}/units_empty.toml --duration 0.01 | no \[\[units\]\]; add one per control unit
hw virtual:map | hw virtual --map {F}/unit_no_id.toml --duration 0.01 | lacks the key 'id'
hw virtual:map | hw virtual --map {F}/unit_id_list.toml --duration 0.01 | unit ids must be distinct integers 0..7, got \[\[1\]\]
hw virtual:map | hw virtual --map {F}/unit_id_big.toml --duration 0.01 | unit ids must be distinct integers 0..7, got \[99\]
hw virtual:map | hw virtual --map {F}/pca_range.toml --duration 0.01 | PCA9685 address must be 0x40..0x7F
hw virtual:map | hw virtual --map {F}/pca_allcall.toml --duration 0.01 | except the All-Call address 0x70
hw virtual:map | hw virtual --map {F}/pca_string.toml --duration 0.01 | PCA9685 address must be 0x40..0x7F .*got '0x40'
hw virtual:map | hw virtual --map {F}/sx_address.toml --duration 0.01 | SX1509 address must be one of
hw virtual:map | hw virtual --map {F}/sx_pins_short.toml --duration 0.01 | sx_pins must list each SX1509 pin 0..15 once
hw virtual:map | hw virtual --map {F}/sx_pins_text.toml --duration 0.01 | sx_pins must list each SX1509 pin 0..15 once
hw virtual:map | hw virtual --map {F}/coil_range.toml --duration 0.01 | coil must be \[row, col\] with 1 <= row, col <= 2, got \[2, 3\]
hw virtual:map | hw virtual --map {F}/coil_twice.toml --duration 0.01 | coil \(1, 1\) is already wired
hw virtual:map | hw virtual --map {F}/coil_missing.toml --duration 0.01 | 1 coils are not wired, first \(2, 2\)
hw virtual:map | hw virtual --map {F}/coil_shape.toml --duration 0.01 | coil must be \[row, col\]
hw virtual:map | hw virtual --map {F}/coil_text.toml --duration 0.01 | a unit drives 1..16 coils, got 3|coil must be
hw virtual:map | hw virtual --map {F}/coils_17.toml --duration 0.01 | a unit drives 1..16 coils, got 25
hw virtual:map | hw virtual --map {F}/coil_limit_50A.toml --duration 0.01 | max_coil_current = 50.0 A is over the 1.0 A per-coil rating
hw virtual:map | hw virtual --map {F}/total_limit_inf.toml --duration 0.01 | max_total_current must be a positive finite number \(A\), got inf
hw virtual:map | hw virtual --map {F}/total_limit_nan.toml --duration 0.01 | max_total_current must be a positive finite number \(A\), got nan
hw virtual:map | hw virtual --map {F}/full_scale_negative.toml --duration 0.01 | full_scale_current must be a positive finite number
hw virtual:map | hw virtual --map {F}/full_scale_text.toml --duration 0.01 | full_scale_current must be a positive finite number .*got '1'
hw virtual:map | hw virtual --map {F}/unknown_key.toml --duration 0.01 | unknown key 'colour'
hw virtual:map | hw virtual --map {F}/mux_no_address.toml --duration 0.01 | \[mux\] needs an 'address'
hw virtual:map | hw virtual --map {F}/mux_address.toml --duration 0.01 | TCA9548A address must be 0x71..0x77
hw virtual:map | hw virtual --map {F}/mux_channel_no_mux.toml --duration 0.01 | mux_channel given but the map has no \[mux\] section
hw virtual:map | hw virtual --map {F}/units_9.toml --duration 0.01 | the firmware drives at most 8 units, the map has 9
hw virtual:map | hw virtual --map {F}/missing.toml --duration 0.01 | no such file
hw virtual:map | hw virtual --map {F}/adir.toml --duration 0.01 | is a directory, not a regular file
hw virtual:map | hw virtual --map {F}/fifo.toml --duration 0.01 | is a FIFO, not a regular file
hw virtual:map | hw virtual --map 13x13 --duration 0.01 | no shipped board map '13x13'
# -- reproduce ------------------------------------------------------------------------------------------------------------
reproduce | reproduce --only nosuch | unknown reproduce step\(s\) nosuch
reproduce | reproduce --only lecture --only nosuch | unknown reproduce step\(s\) nosuch
reproduce | reproduce --only lecture --out afile | --out afile exists and is a regular file, not a directory
reproduce | reproduce --only lecture --out fifo | --out fifo exists and is a FIFO, not a directory
reproduce | reproduce --only lecture --out afile/results | afile is not a directory
reproduce | reproduce --only lecture --out /proc/coilbot-results | cannot create files in /proc
reproduce | reproduce --quick --bogus | No such option: --bogus
# -- sweep ------------------------------------------------------------------------------------------------------------------
sweep | sweep {F}/good.toml | needs --out DIR
sweep | sweep {F}/sweep_latin1.toml --out s | not UTF-8
sweep | sweep {F}/fifo.toml --out s | is a FIFO
sweep | sweep paper_sarsa_seeds --out afile | --out afile exists and is a regular file, not a directory
sweep | sweep paper_sarsa_seeds --out /proc/coilbot-sweep | cannot create files in /proc
sweep | sweep report | needs the sweep folder
sweep | sweep report adir | holds no results.csv
# -- sweep: the spec loader, --out, --ray, the trial limits --------------------------------------------------------
sweep:spec | sweep {F}/sweep_not_toml.toml --out s | is not valid TOML
sweep:spec | sweep {F}/sweep_duplicate_key.toml --out s | duplicate key
sweep:spec | sweep {F}/sweep_no_command.toml --out s | no `command`
sweep:spec | sweep {F}/sweep_command_number.toml --out s | command: expected a string, got 3
sweep:spec | sweep {F}/sweep_command_unknown.toml --out s | command = 'frobnicate' cannot be swept; choose one of learn, train-dqn, evaluate
sweep:spec | sweep {F}/sweep_command_hw.toml --out s | cannot be swept
sweep:spec | sweep {F}/sweep_unknown_key.toml --out s | unknown key 'colour'
sweep:spec | sweep {F}/sweep_no_seeds.toml --out s | no `seeds`
sweep:spec | sweep {F}/sweep_seeds_negative.toml --out s | seeds: expected non-negative integers, got -1
sweep:spec | sweep {F}/sweep_seeds_twice.toml --out s | seed 1 is listed twice
sweep:spec | sweep {F}/sweep_seeds_text.toml --out s | seeds: expected a non-empty list
sweep:spec | sweep {F}/sweep_seeds_huge.toml --out s | seeds count is 1,000,000,000,000, over the limit of 10,000 seeds
sweep:spec | sweep {F}/sweep_seeds_range_keys.toml --out s | seeds: expected \{start = S, count = N\}
sweep:spec | sweep {F}/sweep_retries.toml --out s | retries: expected an integer >= 0, got -1
sweep:spec | sweep {F}/sweep_timeout.toml --out s | timeout: expected seconds per attempt
sweep:spec | sweep {F}/sweep_launcher.toml --out s | launcher: expected a list of non-empty strings
sweep:spec | sweep {F}/sweep_unknown_option.toml --out s | has no option --colour
sweep:spec | sweep {F}/sweep_owned_option.toml --out s | the sweep sets --seed
sweep:spec | sweep {F}/sweep_option_type.toml --out s | \[fixed\] episodes: expected an integer \(the type of --episodes\), got 'many'
sweep:spec | sweep {F}/sweep_refused_trial.toml --out s | \[fixed\] case: expected one of 'deterministic', 'stochastic' \(the type of --case\), got 'wobbly'
sweep:spec | sweep {F}/sweep_grid_empty.toml --out s | \[grid\] is empty
sweep:spec | sweep {F}/sweep_grid_not_list.toml --out s | expected a list of values to try, got 5
sweep:spec | sweep {F}/sweep_grid_empty_list.toml --out s | the list of values is empty
sweep:spec | sweep {F}/sweep_grid_twice.toml --out s | the value 5 is listed twice
sweep:spec | sweep {F}/sweep_grid_overlap.toml --out s | duplicate key 'board'
sweep:spec | sweep {F}/sweep_grid_huge.toml --out s | \[grid\] settings is 997,002,999, over the limit of 100,000 trials; set COILBOT_MAX_TRIALS
sweep:spec | sweep {F}/sweep_grid_and_random.toml --out s | give \[grid\] or \[random\], not both
sweep:spec | sweep {F}/sweep_random_huge.toml --out s | \[random\] samples is 1,000,000,000,000, over the limit of 100,000 trials
sweep:spec | sweep {F}/sweep_random_no_space.toml --out s | \[random.space\] is missing or empty
sweep:spec | sweep {F}/sweep_random_bad_range.toml --out s | needs \[lo, hi\] with lo < hi
sweep:spec | sweep {F}/sweep_random_bad_kind.toml --out s | expected one of \{uniform
sweep:spec | sweep {F}/sweep_random_int_kind.toml --out s | uniform draws floats but --episodes takes int values
sweep:spec | sweep {F}/sweep_cases_empty.toml --out s | cases must be a non-empty array of tables
sweep:spec | sweep {F}/sweep_case_empty.toml --out s | \[\[cases\]\] number 1 is empty
sweep:spec | sweep {F}/sweep_case_overlap.toml --out s | duplicate key 'board'
sweep:spec | sweep {F}/sweep_cases_twice.toml --out s | comes out twice
sweep:spec | sweep {F}/missing.toml --out s | no such file
sweep:spec | sweep {F}/adir.toml --out s | is a directory
sweep | sweep nosuchspec --out s | no shipped sweep spec 'nosuchspec'
sweep | sweep paper_sarsa_seeds --out s.json | names a .json file, but the command writes a directory
sweep | sweep paper_sarsa_seeds --out fifo | --out fifo exists and is a FIFO, not a directory
sweep | sweep paper_sarsa_seeds --out s --max-parallel 0 | --max-parallel must be at least 1, got 0
sweep | sweep paper_sarsa_seeds --out s --ray auto | --ray needs Ray Tune|cannot join a Ray cluster
sweep | sweep {F}/good.toml report --out s | unexpected argument
sweep | sweep report afile | afile holds no results.csv
sweep | sweep report missing | missing holds no results.csv
sweep | sweep paper_sarsa_seeds --out s | cases x settings x seeds is 100, over the limit of 50 trials | COILBOT_MAX_TRIALS=50
sweep:report | sweep report {F}/sweep_report_header_only | results.csv has no trials \(or is not a sweep results table\)
sweep:report | sweep report {F}/sweep_report_binary | sweep results table .*results.csv is not UTF-8 text
sweep:report | sweep report {F}/sweep_report_no_status | results.csv has no trials
sweep:report | sweep report {F}/sweep_report_fifo | sweep_report_fifo holds no results.csv
sweep:report | sweep report {F}/sweep_report_big | sweep results table .* over the limit of 100 bytes | COILBOT_MAX_TEXT_BYTES=100
# -- train-dqn: --overwrite, --resume and --config with options overriding fields, the learner options -------------
train-dqn | train-dqn --out COPY:run_good | --out run already holds files \(a run\?\); add --resume to continue it, --overwrite
train-dqn | train-dqn --out COPY:run_good --resume --overwrite | give --resume .* or --overwrite .*, not both
train-dqn | train-dqn --out {F} --overwrite | --overwrite replaces a coilbot run, but .* has no 'checkpoint' or config.json
train-dqn | train-dqn --out COPY:run_good --overwrite --env coilbot/Lattice-v0 --board 2 --lr nan | lr \(learning rate\) must be a number in \(0, 1\], got nan
train-dqn | train-dqn --out COPY:run_good --overwrite --env NoSuchEnv-v1 | cannot make env 'NoSuchEnv-v1'
train-dqn | train-dqn --out COPY:run_good --overwrite --env coilbot/Lattice-v0 --board 1000000 | --board is 1,000,000, over the limit of 64
train-dqn | train-dqn --out COPY:run_good --overwrite --variant lecture --env coilbot/Pixels-v0 | the lecture DQN needs a tabular env
train-dqn | train-dqn --out COPY:run_good --overwrite --variant lecture --env coilbot/Lattice-v0 --steps 0 | --steps must be a positive integer
train-dqn | train-dqn --out COPY:run_good --overwrite --variant rainbow | unknown DQN variant 'rainbow'
train-dqn | train-dqn --out COPY:run_good --resume --variant lecture | the lecture DQN cannot be resumed
train-dqn | train-dqn --out COPY:run_good --resume --variant rainbow | unknown DQN variant 'rainbow'
train-dqn | train-dqn --out COPY:run_good --resume --lr nan | lr \(learning rate\) must be a number in \(0, 1\], got nan
train-dqn | train-dqn --out COPY:run_good --resume --board 0 | --board must be a positive integer, got 0
train-dqn | train-dqn --out COPY:run_good --resume --goal a,b | --goal must be 2 comma-separated integers
train-dqn | train-dqn --out COPY:run_good --resume --env Pendulum-v1 | cannot make env 'Pendulum-v1' with \{"n": 2\}: TypeError: .*unexpected keyword argument 'n'
train-dqn | train-dqn --out r --lr 0 | lr \(learning rate\) must be a number in \(0, 1\], got 0.0
train-dqn | train-dqn --out r --lr 2 | lr \(learning rate\) must be a number in \(0, 1\], got 2.0
train-dqn | train-dqn --out r --lr inf | lr \(learning rate\) must be a number in \(0, 1\], got inf
train-dqn | train-dqn --out r --gamma 1.5 | gamma \(discount\) must be a number in \[0, 1\], got 1.5
train-dqn | train-dqn --out r --gamma nan | gamma \(discount\) must be a number in \[0, 1\], got nan
train-dqn | train-dqn --out r --gamma -0.1 | gamma \(discount\) must be a number in \[0, 1\], got -0.1
train-dqn | train-dqn --out r --batch-size 0 | batch_size must be a positive integer, got 0
train-dqn | train-dqn --out r --batch-size -4 | batch_size must be a positive integer, got -4
train-dqn | train-dqn --out r --buffer-size 0 | buffer_size must be a positive integer, got 0
train-dqn | train-dqn --out r --buffer-size 1000000000000 | buffer_size must be a positive integer <= 1,000,000,000, got 1000000000000
train-dqn | train-dqn --out r --batch-size many | Invalid value for '--batch-size'
train-dqn | train-dqn --out r.json | --out 'r.json' names a .json file, but the command writes a directory
train-dqn | train-dqn --out r --tensorboard --steps 0 | tensorboard|--steps must be a positive integer
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_lecture_no_npz | is a lecture-DQN run; it cannot be resumed or reused with --config
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_good --lr nan | lr \(learning rate\) must be a number in \(0, 1\], got nan
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_good --board 1000000 | --board is 1,000,000, over the limit of 64
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_good --variant rainbow | unknown DQN variant 'rainbow'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_good --env NoSuchEnv-v2 | cannot make env 'NoSuchEnv-v2'
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_good --steps -1 | total_steps must be a positive integer
train-dqn:ckpt | train-dqn --out r --config {F}/ckpt_good/model.safetensors | not valid JSON|not UTF-8
# -- evaluate --video ----------------------------------------------------------------------------------------------
evaluate | evaluate {F}/ckpt_good --video x.png | --video must name a .gif or .mp4 file, got 'x.png'
evaluate | evaluate {F}/ckpt_good --video adir.gif | --video 'adir.gif' is a directory
evaluate | evaluate {F}/ckpt_good --video fifo.gif | --video fifo.gif exists and is a FIFO
evaluate | evaluate {F}/ckpt_good --video link.gif | --video link.gif exists and is a symlink
evaluate | evaluate {F}/ckpt_good --video missing/v.gif | directory missing does not exist
evaluate | evaluate {F}/ckpt_good --video afile/v.gif | afile is not a directory
evaluate | evaluate {F}/ckpt_good --video /proc/coilbot-v.gif | cannot create files in /proc
evaluate | evaluate {F}/ckpt_good --video v.gif --video-episodes 0 | --video-episodes must be a positive integer, got 0
evaluate | evaluate {F}/ckpt_good --video v.gif --video-episodes -2 | --video-episodes must be a positive integer, got -2
evaluate | evaluate {F}/ckpt_lecture_no_npz --video v.gif | lecture.npz: no such file
evaluate | evaluate {F}/ckpt_model_garbage --video v.gif | is not a readable safetensors file
# -- solve --epsilon -----------------------------------------------------------------------------------------------
solve | solve {F}/good.json --epsilon nan | epsilon must be a positive finite number, got nan
solve | solve {F}/good.json --epsilon 0 | epsilon must be a positive finite number, got 0.0
solve | solve {F}/good.json --epsilon -1 | epsilon must be a positive finite number, got -1.0
solve | solve {F}/good.json --epsilon inf | epsilon must be a positive finite number, got inf
solve | solve {F}/good.json --epsilon 0.01 --method policy-iteration | --epsilon \(the span stopping rule\) is for value-iteration, q-iteration and modified-policy-iteration, not policy-iteration
# -- plan --robot S:G ----------------------------------------------------------------------------------------------
plan | plan --board 4 --separation 2 --robot 1:41 --robot 1:37 | robots 0 and 1 are too close at the start: states 1 and 1
plan | plan --board 4 --separation 2 --robot 1:41 --robot 5:41 | robots 0 and 1 have the same goal 41
plan | plan --board 4 --separation 2 --robot 1:41 --robot 5:37 --obstacle 41 | goal 41 of robot 0 is an obstacle
plan | plan --board 4 --robot 1:99999 | goal must be an integer in 1..41, got 99999
plan | plan --board 4 --robot :41 | --robot takes START:GOAL
plan | plan --board 4 --robot 1:41 --goal 41 | give robots either with --start/--goal
plan | plan --board 1000000 --robot 1:2 | over the limit of 64
# -- hw virtual --listen, --board N beside --map (and the 0.1 spellings, noted) ------------------------------------
hw virtual | hw virtual --listen 70000 --duration 0.01 | --listen must be an integer in 0..65535, got 70000
hw virtual | hw virtual --listen -1 --duration 0.01 | --listen must be an integer in 0..65535, got -1
hw virtual | hw virtual --listen 5 --port 6 --duration 0.01 | --port 6 and --listen 5 disagree
hw virtual | hw virtual --listen x --duration 0.01 | Invalid value for '--listen'
hw virtual | hw virtual --board 2 --map 8x8 --duration 0.01 | --map 8x8 is a 8x8 board, but --board says 2
hw virtual | hw virtual --board 0 --duration 0.01 | --board must be a positive number of coils per side, got 0
hw virtual | hw virtual --board 5 --duration 0.01 | shipped board maps exist for 8x8 and 11x11
hw virtual | hw virtual --board 1000000 --duration 0.01 | shipped board maps exist for 8x8 and 11x11 boards, got n=1000000
hw virtual | hw virtual --board {F}/good.toml --map 8x8 --duration 0.01 | --board is the board size .* beside --map 8x8
hw virtual:map | hw virtual --board {F}/n_zero.toml --duration 0.01 | rows must be a positive integer, got 0 .*hw virtual --board MAP is deprecated
# -- hw check --board N beside --map (and the 0.1 spelling, noted) -------------------------------------------------
hw check | hw check --port afile --board 2 --map 8x8 | is a 8x8 board, but --board says 2
hw check | hw check --port afile --board 0 | --board must be a positive number of coils per side, got 0
hw check | hw check --port afile --board 1000000 | shipped board maps exist for 8x8 and 11x11 boards, got n=1000000
hw check:map | hw check --port afile --board {F}/latin1.toml | not UTF-8 .*hw check --board MAP is deprecated
# -- run --board N, --port (and the 0.1 spellings, noted), --log suffixes ------------------------------------------
run | run --board 0 | --board must be a positive number of coils per side, got 0
run | run --board -3 | --board must be a positive number of coils per side, got -3
run | run --board 1000000 | --board is 1,000,000, over the limit of 64
run | run --size 8 --board 11 | --size 8 and --board 11 disagree
run | run --board socket://127.0.0.1:1 --port virtual | --board is the board size .* beside --port virtual
run | run --board socket://127.0.0.1:1 | --camera sim shows the simulated robot.*run --board PORT is deprecated
run | run --log x.csv | --log 'x.csv' names a .csv file, but the command writes a directory
run | run --log link.json | names a .json file
# -- learn --actions, --window, --window-unit ----------------------------------------------------------------------
learn | learn --algo sarsa --board 2 --actions 3 | --actions must be 4 .* or 5 .*, got 3
learn | learn --algo sarsa --env CliffWalking-v1 --actions 4 | --actions applies to --board only
learn | learn --algo sarsa --board 2 --window 5 | --window applies to --algo paper-sarsa only
learn | learn --algo q-learning --board 2 --window-unit steps | --window-unit applies to --algo paper-sarsa only
learn | learn --algo paper-sarsa --board 2 --window 0 | window must be a positive integer, got 0
learn | learn --algo paper-sarsa --board 2 --window -1 | window must be a positive integer, got -1
learn | learn --algo paper-sarsa --board 2 --window-unit hours | Invalid value for '--window-unit'
# -- reproduce --out suffixes --------------------------------------------------------------------------------------
reproduce | reproduce --only lecture --out r.json | names a .json file, but the command writes a directory
reproduce | reproduce --only lecture --out link.json | names a .json file
# -- mdp --out suffixes, physics obstacles -------------------------------------------------------------------------
mdp | mdp waypoint --board 2 --out x.gif | --out must name a .json or .npz file, got 'x.gif'
# -- simulate --out suffix, a small board's states -----------------------------------------------------------------
simulate | simulate --path 138 149 --out x.GIF.png | --out must name a .gif file
simulate | simulate --board 2 --path 1 99 --out x.gif | waypoint state must be an integer in 1..13, got 99
# -- the CLI itself --------------------------------------------------------------------------------------------------------
cli | frobnicate | No such command 'frobnicate'
cli | solve --frobnicate {F}/good.json | No such option: --frobnicate
cli | hw frobnicate | No such command 'frobnicate'
# -- bench, board, lab ------------------------------------------------------------------------------------------------
calibrate | calibrate nosuch --out r.toml | log nosuch: no phases.csv; give directories written by `coilbot run --log DIR`
calibrate | calibrate adir --out r.toml | log adir: no phases.csv
calibrate | calibrate adir --out r.json | --out must name a .toml file, got 'r.json'; change the suffix
calibrate | calibrate adir --out r.toml --board 0 | board size \(coils per side\) must be a positive integer, got 0
bench | bench nosuch | unknown bench task\(s\) nosuch; choose from swap-2-4x4
bench | bench --seed -1 | --seed must be a non-negative integer, got -1
bench | bench --out real.json | --out 'real.json' names a .json file, but the command writes a directory
bench | bench --model nosuch | Invalid value for '--model'
board | board init --out b.json | --out must name a .toml file, got 'b.json'; change the suffix
board | board init --out b.toml --rows 0 | board rows \(coils per column\) must be a positive integer, got 0
board | board init --out b.toml --rows 100000 | board rows \(coils per column\) is 100,000, over the limit of 64
board | board show missing.toml | board file 'missing.toml' does not exist; write one with `coilbot board init
board | board show real.json | board file real.json is not valid TOML
lab | lab --http-port 70000 | --http-port must be an integer in 0..65535, got 70000
lab | lab --http-port 0 --board 0 | board size \(coils per side\) must be a positive integer, got 0
lab | lab --http-port 0 --fps 0 | fps must be a number in \(0, 60\], got 0.0
"""


def cases() -> list[tuple[str, str, str, dict]]:
    """``(group, argv, pattern, env)`` of every case in :data:`TABLE`, in order."""
    out = []
    for line in TABLE.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        group, argv, pattern, *env = (part.strip() for part in line.split(" | "))
        out.append((group, argv, pattern, dict(e.split("=", 1) for e in env)))
    return out
