# The paper's claims and where this benchmark measures them. `python scripts/claims.py` turns them,
# with the committed `hepi report` outputs (`report`: a folder of docs/media/experiments/, its
# final.csv or generalization.csv), into the table of docs/RESULTS.md ("The paper's claims");
# `--readme` into the README's. A claim without `compare` is not measured yet: `status` says why.
#
# Per claim: claim (the paper's words), short (the README's), experiment, command, and either
# report + compare, or status. compare: the pairs the claim is about, each {task, a, b, relation}
# with a and b methods as the report names them ("hepi + trpl") and relation "greater" (a above b)
# or "similar"; `where` picks rows by other columns (generalization: "trained on"), `label` names
# such a group (default: the task and `where`); a_where / b_where add one side's own columns (one
# method in two settings: robustness's resolution or noise). table /
# metric: the report's file and column (default final / success). note: what our setting differs
# in, measured (RESULTS.md's other sections give the numbers); short_note: the README's.

- claim: '"HEPi and EMPN perform similarly on the 2D tasks"'
  short: HEPi and EMPN similar on the 2D tasks
  experiment: '`main` on rigid-sliding (320k frames) and rope-closing (160k)'
  command: hepi train -m experiment=main scale=cpu
  report: main-cpu
  compare:
    - {task: rigid-sliding, a: hepi + trpl, b: empn + trpl, relation: similar}
    - {task: rope-closing, a: hepi + trpl, b: empn + trpl, relation: similar}

- claim: on rope-closing "the Transformer exhibits poor generalization"
  short: the Transformer behind HEPi on rope-closing
  experiment: the same
  command: hepi train -m experiment=main scale=cpu
  report: main-cpu
  compare:
    - {task: rope-closing, a: hepi + trpl, b: transformer + trpl, relation: greater}
  note: one Transformer seed at 0, two at 0.75 and 1.0

- claim: on rigid-sliding "HEPi and Transformer policies perform comparably"
  short: HEPi and the Transformer comparable on sliding
  experiment: the same
  command: hepi train -m experiment=main scale=cpu
  report: main-cpu
  compare:
    - {task: rigid-sliding, a: hepi + trpl, b: transformer + trpl, relation: similar}
  note: 'at 320k frames (the paper trains 20M) the Transformer has not learned the turn; at 2M frames
    it had not either (Learning), nor with near-zero initial mean actions (`mean_init=0.01`, 3 seeds:
    0.125, 0.045, 0.035 on 200 scenes; it translates, return -3.2 to -3.8)'
  short_note: the Transformer at 320k frames (the paper's 20M)

- claim: on rigid-insertion, HEPi and the Transformer "comparably"; EMPN "gets stuck in local optima"
  short: on insertion EMPN stalls, HEPi and the Transformer comparable
  experiment: '`main` on rigid-insertion (960k frames, last evaluation on 50 scenes)'
  command: hepi train -m experiment=main scale=cpu task=rigid-insertion
  report: main-cpu-rigid-insertion
  compare:
    - {task: rigid-insertion, a: hepi + trpl, b: empn + trpl, relation: greater}
    - {task: rigid-insertion, a: hepi + trpl, b: transformer + trpl, relation: similar}
  note: 'per seed HEPi 0.66, 0.14, 0.00 and EMPN 0.80, 0.00, 0.84; on seed 1 neither equivariant
    model gets past the turn. The Transformer never inserts in 960k frames (the paper trains 20M),
    nor at 3x the frames (2 seeds) or the paper''s hidden 64 (3 seeds): its rotation term stays at the
    random level and it pushes the object away; with near-zero initial mean actions
    (`mean_init=0.01`, 3 seeds) one seed begins to turn (2% on 200 scenes), the others do not'
  short_note: the Transformer never inserts in 960k frames, nor at 3x the frames or hidden 64

- claim: on cloth-hanging "HEPi shows a significant advantage, outperforming both baselines"
  short: on cloth-hanging HEPi ahead of both baselines
  experiment: '`main` on cloth-hanging (400k frames; last.pt on 200 scenes)'
  command: hepi train -m experiment=main scale=cpu task=cloth-hanging
  report: main-cpu-cloth-hanging
  compare:
    - {task: cloth-hanging, a: hepi + trpl, b: empn + trpl, relation: greater}
    - {task: cloth-hanging, a: hepi + trpl, b: transformer + trpl, relation: greater}
  note: 'per seed HEPi 0.330, 0.110, 0.260, EMPN 0.285, 0.045, 0.185 and the Transformer 0.115, 0.045,
    0.070 (last.pt on the 20 held-out holes: HEPi 0.280, 0.105, 0.215, EMPN 0.255, 0.085, 0.200, the
    Transformer 0.125, 0.055, 0.035); 400k frames per run, the paper''s 5M, with the CPU
    preset of each model (ori_dim 8 / hidden 32 for HEPi and EMPN, the paper''s 16 / 64)'
  short_note: 400k frames per run (the paper's 5M)

- claim: '"PPO struggles ... TRPL provides more stability" (cloth-hanging)'
  short: TRPL ahead of PPO on cloth-hanging
  experiment: '`algo` on cloth-hanging (HEPi, 400k frames; last.pt on 200 scenes; TRPL: the `main` runs)'
  command: hepi train -m experiment=algo scale=cpu task=cloth-hanging model=hepi
  report: algo-cpu-cloth-hanging
  compare:
    - {task: cloth-hanging, a: hepi + trpl, b: "hepi + ppo, arm=ppo-0.1", relation: greater}
    - {task: cloth-hanging, a: hepi + trpl, b: "hepi + ppo, arm=ppo-0.2", relation: greater}
  note: 'per seed TRPL 0.330, 0.110, 0.260, PPO clip 0.1 0.420, 0.120, 0.125 and clip 0.2 0.235, 0.095,
    0.225; the clips chosen as the paper does (the two best evaluation returns of 0.1 / 0.2 / 0.3 /
    0.5) on one seed at 200k frames (the paper: 5 seeds), 400k frames per run (its 5M). What differs,
    measured: TRPL learns first (evaluation return >= -0.8 after 48k-112k frames, PPO clip 0.2
    80k-176k, clip 0.1 112k-256k) with larger steps (projected KL per update, median 0.021-0.022,
    against PPO''s 0.0045-0.0052 and 0.0014-0.0016) and a rising entropy (17.0 to 20.2-20.6 nats; PPO
    16.5-17.9); no PPO run collapses at this budget'
  short_note: no PPO run collapses in 400k frames (the paper's 5M); TRPL learns first

- claim: '"in tasks with a lower-dimensional action space, such as 2D environments, well-tuned PPO performs
    comparably to TRPL in terms of final average return, though being less sample efficient"'
  short: tuned PPO comparable to TRPL on 2D tasks
  experiment: '`algo` on rigid-sliding (HEPi, 320k frames; last.pt on 200 scenes; final return)'
  command: hepi train -m experiment=algo scale=cpu model=hepi
  report: algo-cpu-rigid-sliding
  metric: return
  compare:
    - {task: rigid-sliding, a: "hepi + ppo, arm=ppo-0.1", b: "hepi + trpl, arm=trpl", relation: similar}
    - {task: rigid-sliding, a: "hepi + ppo, arm=ppo-0.2", b: "hepi + trpl, arm=trpl", relation: similar}
  note: 'in each arm two seeds learn the turn and one does not (last.pt success per seed TRPL 0.005,
    1.0, 1.0, PPO clip 0.1 1.0, 1.0, 0.035, clip 0.2 0.90, 0.065, 1.0); the clips chosen by best
    evaluation return on seed 0 (of 0.1 / 0.2 / 0.3 / 0.5), 320k frames per run (the paper''s 20M).
    Sample efficiency does not separate them: 80% evaluation success first at 80k and 288k frames
    (TRPL), 208k and 256k (clip 0.1), 112k and 160k (clip 0.2)'
  short_note: one seed in three fails in every arm; no difference in sample efficiency at 320k frames

- claim: '"HEPi maintains high performance across resolutions with only mild degradation at higher
    noise levels" (rigid-pushing): the noise'
  short: HEPi robust to observation noise (pushing)
  experiment: '`robustness` on rigid-pushing (HEPi trained at low resolution with noise 0.01 on the
    normalized inputs, 1.6M frames; best.pt on 50 scenes per grid cell)'
  command: hepi train -m experiment=robustness scale=cpu
  report: robustness-cpu
  table: robustness
  compare:
    - {task: rigid-pushing, where: {resolution: low}, label: low resolution, a: hepi + trpl,
       a_where: {noise pos (m): 0.0, noise vel (m/s): 0.0}, b: hepi + trpl,
       b_where: {noise pos (m): 0.02, noise vel (m/s): 0.2}, relation: similar}
    - {task: rigid-pushing, where: {resolution: low}, label: low resolution, a: hepi + trpl,
       a_where: {noise pos (m): 0.0, noise vel (m/s): 0.0}, b: hepi + trpl,
       b_where: {noise pos (m): 0.05, noise vel (m/s): 0.2}, relation: similar}
  note: 'seed 1 never learns to reach the object in 1.6M frames (0-2% on every cell), so the CIs
    reach down to a failed seed; the two that learn, success without noise 0.54 and 0.66, up to
    0.02 m / 0.2 m/s 0.32-0.64 and 0.46-0.72, at 0.05 m 0.18-0.24 and 0.18-0.28 (more than mild:
    return -0.75 to -0.97 on seed 2)'
  short_note: one seed of three never learns (wide CIs); the two that do, 0.54 and 0.66 -> 0.18-0.28 at 0.05 m

- claim: the same, across resolutions (rigid-pushing, trained on low resolution)
  short: HEPi robust to object resolution (pushing)
  experiment: the same (high resolution - 1226 real nodes per object on average, the paper's ~1200)
  command: hepi train -m experiment=robustness scale=cpu
  report: robustness-cpu
  table: robustness
  compare:
    - {task: rigid-pushing, where: {noise pos (m): 0.0, noise vel (m/s): 0.0}, label: no noise,
       a: hepi + trpl, a_where: {resolution: low}, b: hepi + trpl, b_where: {resolution: high},
       relation: similar}
  note: 'one seed of three never learns; the two that do, success 0.54 and 0.66 at low and 0.44 and
    0.58 at high resolution (return -0.751 / -0.829 and -0.768 / -0.760)'
  short_note: one seed of three never learns (wide CIs); the two that do, 0.54 / 0.66 -> 0.44 / 0.58

- claim: '"HEPi generalizes better than the Transformer" (rigid-sliding)'
  short: HEPi generalizes to unseen shapes better than the Transformer (sliding)
  experiment: '`generalization` on rigid-sliding (unseen shapes, best.pt on 50 scenes)'
  command: hepi train -m experiment=generalization scale=cpu
  report: generalization-cpu
  table: generalization
  metric: success (unseen)
  compare:
    - {task: rigid-sliding, where: {trained on: "[plus]"}, label: "1 training shape", a: hepi + trpl,
       b: transformer + trpl, relation: greater}
    - {task: rigid-sliding, where: {trained on: "[plus,star]"}, label: "2", a: hepi + trpl,
       b: transformer + trpl, relation: greater}
    - {task: rigid-sliding, where: {trained on: "[plus,star,pentagon]"}, label: "3", a: hepi + trpl,
       b: transformer + trpl, relation: greater}
  note: the Transformer does not learn its training shapes either (0.05-0.11)
  short_note: the Transformer does not learn its training shapes either

- claim: the same on rigid-insertion
  short: the same on insertion
  experiment: '`generalization` on rigid-insertion'
  command: hepi train -m experiment=generalization scale=cpu task=rigid-insertion
  status: 'not run, it does not fit the cpu scale: 18 runs of 960k frames (HEPi 115-120 min, the
    Transformer 13-36 min per run beside a second job in `main` on rigid-insertion), about 21 h, 11 h
    with 2 jobs; and there HEPi succeeds on 0.27 [0.00, 0.66] of its own shapes'' scenes (one seed of
    three at 0.00) and the Transformer on none, so unseen-shape success would compare rates near zero'
