"""``offline-mujoco`` (thesis §7.5-7.7, Tables 7.1/7.2, Fig 7.2, 7.3, 7.5, 7.6): one-step vs
multi-step vs iterative offline RL on locally generated MuJoCo datasets.

Per cell ``(env, dataset kind, seed)``:

1. the D4RL-style datasets of the env are generated once with frugalrl's SAC
   (:func:`frugalrl.offline.behaviour.generate`; cached under the user data folder and
   shared by all cells through a file lock);
2. ``beta_hat`` and ``Q^beta`` are trained once (Alg. 3,
   :func:`frugalrl.offline.benchmark.fit_shared`) and every algorithm and every
   hyperparameter of its Table 7.3 set (:func:`frugalrl.offline.sweep.sweep_runs`) is
   warm-started from them, as the thesis does;
3. each policy (:func:`frugalrl.offline.benchmark.fit_and_measure`) is evaluated by its
   mean action on ``eval_episodes`` episodes; scores are normalised with the *measured*
   random and expert returns of the generator (the D4RL references are for D4RL's own
   data; both are recorded);
4. diagnostics (§7.6): ``KL(pi || beta_hat)`` on dataset states, and the learned Q at
   each evaluation episode's first state-action minus that episode's discounted return
   (a Monte-Carlo ``Q^pi`` with one rollout);
5. on the diagnostic datasets (``diag_envs`` x ``diag_kinds``; the thesis: halfcheetah-
   medium), Fig 7.3 and 7.5 (App. 7.C.2/7.C.4): ``mc_pairs`` state-actions drawn once
   from the training data are tracked over training. At every ``diag_every`` policy
   steps (through :func:`~frugalrl.offline.fit`'s ``critic_checkpoint``, no extra
   training of the policy) and for the final policy of each ``diag_algos`` run, their
   Monte-Carlo ``Q^pi`` (``mc_rollouts`` rollouts of the sampled policy from the
   restored MuJoCo state) is compared with the *training* Q (the Q the policy is being
   improved against) and ``KL(pi || beta_hat)`` is estimated. For ``heldout_algos``
   (final policies) and ``heldout_curve_algos`` (every checkpoint) an *independently
   trained* ``Q^pi`` is fitted from scratch by FQE on held-out data sampled with
   ``beta_hat`` (the training set's size, as App. 7.C.2) and compared at the same
   state-actions: the MSE curves and KL-MSE scatter of Fig 7.3 and the two
   over-estimation histograms of Fig 7.5.

Algorithms are tuned as in Tables 7.1/7.2: per dataset, the hyperparameter with the
best mean score over seeds. Quick scale runs Hopper with a weak SAC "expert" (a few
thousand steps), small networks and the three algorithms the claims need, on a
three-value subset of the alpha set; standard scale runs the three tasks' random and
medium data with a 100k-step SAC expert and 5 seeds (see :func:`make_config`); paper
scale runs the thesis's grid.

Every claim compares per-seed values (seeds share beta_hat and Q^beta within a cell, so
the values of two algorithms are paired by seed) and is decided
(:func:`frugalrl.runner.evidence.decide`) when the 95% bootstrap interval of each
paired difference it needs lies wholly on one side of 0. The claims live in
``_offline_mujoco_claims`` (their aggregation over cells in ``_offline_mujoco_evidence``),
the plots in ``_offline_mujoco_plots``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from frugalrl.agents.sac.config import SACConfig
from frugalrl.core.errors import InputError
from frugalrl.experiments._offline_mujoco_claims import claims
from frugalrl.experiments._offline_mujoco_plots import plots
from frugalrl.offline import load_d4rl
from frugalrl.offline.behaviour import (
    MIX_PROPORTIONS,
    PRESETS,
    GenerateConfig,
    GenerateResult,
    generate,
    mixture_kind,
)
from frugalrl.offline.benchmark import DiagnosisPlan, fit_and_measure, fit_shared
from frugalrl.offline.drivers import SWEEPS, OfflineConfig
from frugalrl.offline.sweep import SweepRun, operator_of, sweep_config, sweep_runs
from frugalrl.runner.experiment import SCALES, Cell, Experiment, Metrics
from frugalrl.runner.shared_inputs import check_matches_finished

PAPER_ALGOS = (
    "bc",
    "onestep-easybcq",
    "onestep-revkl",
    "onestep-expweight",
    "multistep-revkl",
    "iterative-revkl",
)
"""Tables 7.1 and 7.2."""

QUICK_GENERATION = GenerateConfig(
    sac_steps=8_000,
    dataset_steps=5_000,
    eval_every=1_000,
    eval_episodes=3,
    sac_config=SACConfig(actor_hidden=(64, 64), critic_hidden=(64, 64), buffer_size=8_000),
)
"""About a minute of SAC on a CPU: a weak expert, so 'medium' is a third of a weak return."""

STANDARD_GENERATION = GenerateConfig(
    sac_steps=100_000, dataset_steps=100_000, eval_every=5_000, eval_episodes=5
)
"""SAC's ``default`` preset (2x256, lr 3e-4, batch 256) for 100k steps per task (D4RL: 1M)
and 100k transitions per kind (D4RL: 1M): about 15 CPU-minutes per task (SAC timed at 7.6 ms
per environment step on one core)."""


@dataclass(frozen=True)
class OfflineMujocoConfig:
    """Config of the offline MuJoCo benchmark."""

    seeds: int = 2
    """Training seeds per dataset (Tables 7.1/7.2: 3)."""
    envs: tuple[str, ...] = ("Hopper-v5",)
    """MuJoCo tasks (paper: HalfCheetah, Hopper, Walker2d)."""
    kinds: tuple[str, ...] = ("random", "medium")
    """Dataset kinds (paper: random, medium, medium-replay, medium-expert)."""
    mixtures: tuple[float, ...] = ()
    """Random/medium mixture proportions p_m of Fig 7.6 (paper: all of §7.7's)."""
    algos: tuple[str, ...] = ("bc", "onestep-revkl", "iterative-revkl")
    """Algorithms (keys of :data:`frugalrl.offline.ALGOS`)."""
    mixture_algos: tuple[str, ...] = ("onestep-revkl", "multistep-revkl", "iterative-revkl")
    """Algorithms run on the mixtures (Fig 7.6: reverse KL, all three drivers)."""
    sweeps: dict[str, tuple[float, ...]] = field(
        default_factory=lambda: {
            "revkl": (0.1, 1.0, 10.0),
            "easybcq": (2, 10, 50),
            "expweight": (0.3, 3.0, 30.0),
        }  # fmt: skip
    )
    """Hyperparameter values per operator (paper: the Table 7.3 sets)."""
    generation: GenerateConfig = QUICK_GENERATION
    """How the datasets are generated (SAC steps, transitions per kind)."""
    data_seed: int = 0
    """Seed of the generated datasets (one dataset per kind, as in D4RL)."""
    data_dir: str | None = None
    """Where datasets are cached (``None``: the user data folder)."""
    preset: str = "quick"
    """Offline preset of :func:`frugalrl.offline.make_config`."""
    hidden: tuple[int, ...] = (64, 64)
    """Network widths (paper: 2x1024)."""
    batch_size: int = 256
    """Minibatch size (paper: 512)."""
    bc_steps: int = 2_000
    """beta_hat steps (paper: 500k)."""
    q_steps: int = 3_000
    """Q^beta steps (paper: 2M)."""
    pi_steps: int = 1_000
    """Policy steps of every driver (paper: 100k)."""
    multi_q_steps: int = 1_000
    """Multi-step FQE steps per improvement (paper: 200k)."""
    eval_episodes: int = 5
    """Evaluation episodes per policy (paper: 100)."""
    kl_states: int = 1_000
    """Dataset states of the KL(pi || beta_hat) estimate."""
    curve_every: int = 500
    """Evaluate the policy every this many policy steps during training (Fig 7.2's
    learning curves); the final policy is always evaluated."""
    diag_envs: tuple[str, ...] | None = None
    """Tasks whose cells run the Fig 7.3/7.5 diagnostics (``None``: all of ``envs``;
    the thesis: halfcheetah)."""
    diag_kinds: tuple[str, ...] = ("medium",)
    """Dataset kinds with the Fig 7.3/7.5 diagnostics (the thesis: medium)."""
    diag_algos: tuple[str, ...] = ("onestep-revkl", "multistep-revkl", "iterative-revkl")
    """Algorithms whose Q error and KL are tracked over training (those the cell runs)."""
    diag_every: int = 500
    """Diagnose the policy every this many policy steps (App. 7.C.2: 5000); the final
    policy is always diagnosed."""
    mc_pairs: int = 10
    """Training state-actions whose Monte-Carlo Q^pi is tracked (App. 7.C.2: 1000)."""
    mc_rollouts: int = 3
    """Rollouts per state-action (App. 7.C.2: 3)."""
    mc_horizon: int = 1000
    """Steps per Monte-Carlo rollout at most (terminations end them earlier)."""
    heldout_steps: int | None = None
    """Held-out transitions sampled with beta_hat (``None``: the training set's size,
    App. 7.C.2)."""
    heldout_q_steps: int | None = None
    """FQE steps of each independently trained Q^pi (App. 7.C.2: 1M). ``None``: the
    iterative training Q's whole budget, ``q_steps + 2 * pi_steps`` -- at quick scale no
    Q is near convergence, and a control trained for fewer steps would under-estimate
    by construction."""
    heldout_algos: tuple[str, ...] = ("iterative-revkl",)
    """Algorithms whose final policies get an independently trained Q^pi (Fig 7.5)."""
    heldout_curve_algos: tuple[str, ...] = ("iterative-revkl",)
    """Algorithms whose checkpointed policies get one too (Fig 7.3: iterative)."""
    revkl_q: str = "shared"
    """Reverse KL's ``E_pi Q`` term (:attr:`frugalrl.offline.drivers.OfflineConfig.revkl_q`):
    ``"shared"`` (Q over the KL's 10 samples) or ``"single"`` (one sample, the authors'
    code; the thesis text does not say)."""
    scale: str = "quick"
    """The :func:`make_config` scale these settings are (named in the claims' notes)."""

    def all_kinds(self) -> list[str]:
        """The dataset kinds of the cells: ``kinds``, then one per mixture."""
        return [*self.kinds, *(mixture_kind(p) for p in self.mixtures)]

    def runs(self, kind: str) -> list[SweepRun]:
        """Every policy a cell of ``kind`` trains (:func:`~frugalrl.offline.sweep.sweep_runs`
        of its algorithms over ``sweeps``)."""
        return sweep_runs(self.mixture_algos if kind.startswith("mixture-") else self.algos,
                          self.sweeps)  # fmt: skip

    def diagnoses(self, env: str, kind: str) -> bool:
        """Whether the cells of ``(env, kind)`` run the Fig 7.3/7.5 diagnostics."""
        envs = self.envs if self.diag_envs is None else self.diag_envs
        return env in envs and kind in self.diag_kinds

    def diag_datasets(self) -> list[tuple[str, str]]:
        """The ``(env, kind)`` whose cells run the diagnostics."""
        return [(e, k) for e in self.envs for k in self.all_kinds() if self.diagnoses(e, k)]

    def independent_q_steps(self) -> int:
        """FQE steps of an independently trained Q^pi (see ``heldout_q_steps``)."""
        if self.heldout_q_steps is not None:
            return self.heldout_q_steps
        return self.q_steps + 2 * self.pi_steps


def make_config(scale: str) -> OfflineMujocoConfig:
    """Quick: Hopper random/medium, small nets and budgets; paper: App. 7.C and Table 7.3.

    ``standard`` (about 2.3 hours on 2 cores, estimated from timed pieces: docs/offline.md)
    is the smallest grid on which Tables 7.1/7.2's and §7.6's comparisons can be decided:

    - HalfCheetah, Hopper and Walker2d, ``random`` and ``medium`` (6 of Tables 7.1/7.2's 9
      MuJoCo cells): every claim reads random or medium data only; the 15 medium-replay
      cells would add about 45 minutes (1.5 CPU-hours), past the budget. No mixtures
      (Fig 7.6 makes no claim here).
    - 5 seeds (the thesis: 3), the fewest that :mod:`frugalrl.runner.evidence` lets decide.
    - Data: SAC's default preset for 100k steps per task and 100k transitions per kind
      (:data:`STANDARD_GENERATION`; D4RL: 1M and 1M), generated once per task and shared by
      every cell through the cache; scores are against that SAC's measured expert return.
    - BC, one-step and iterative reverse KL (the claims' algorithms) over alpha in
      {0.1, 1, 10}, a two-decade subset of Table 7.3's set (Fig 7.2's axis).
    - 2x256 networks and batch 256 (the thesis: 2x1024, 512; 2x1024 costs about 16 times
      as much per step on a CPU). Adam 1e-4 as the thesis. beta_hat 10k steps, Q^beta 20k,
      5k policy steps for every driver (iterative: 10k more Q steps), i.e. App. 7.C's
      500k/2M/100k divided by 50, 100 and 20: the policy steps are the dominant cost
      (timed at 5.5 ms one-step, 10 ms iterative, per step on one core; about 6 minutes
      per cell with its evaluations).
    - ``revkl_q="single"`` (the authors' code: Q of one policy sample; the thesis text
      gives no number) halves the policy step's cost against the default's 10 samples.
    - 20 evaluation episodes per policy (the thesis: 100), learning curves every 1000 steps.
    - Fig 7.3/7.5 on halfcheetah-medium, as the thesis: 100 state-actions x 3 rollouts
      (the thesis: 1000 x 3) of at most 500 steps (gamma^500 = 0.007 of the tail is left
      out; the same Q_MC is subtracted from both Q's a claim compares), one checkpoint at
      3000 policy steps and the final policy (the thesis: every 5000 of 100k), and an
      independent Q^pi trained for the iterative training Q's whole budget (30k FQE steps;
      the thesis: 1M) on 100k held-out beta_hat transitions: about 7 more minutes per
      seed, most of it those FQE fits.
    """
    if scale == "quick":
        return OfflineMujocoConfig()
    if scale == "standard":
        return OfflineMujocoConfig(
            seeds=5,
            envs=("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"),
            kinds=("random", "medium"),
            algos=("bc", "onestep-revkl", "iterative-revkl"),
            sweeps={
                "revkl": (0.1, 1.0, 10.0),
                "easybcq": (2, 10, 50),
                "expweight": (0.3, 3.0, 30.0),
            },
            generation=STANDARD_GENERATION,
            preset="paper",
            hidden=(256, 256),
            batch_size=256,
            bc_steps=10_000,
            q_steps=20_000,
            pi_steps=5_000,
            multi_q_steps=10_000,
            eval_episodes=20,
            curve_every=1_000,
            diag_envs=("HalfCheetah-v5",),
            diag_every=2_500,
            mc_pairs=100,
            mc_horizon=500,
            revkl_q="single",
            scale="standard",
        )
    if scale == "paper":
        return OfflineMujocoConfig(
            seeds=3,
            envs=("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"),
            kinds=("random", "medium", "medium-replay", "medium-expert"),
            mixtures=MIX_PROPORTIONS,
            algos=PAPER_ALGOS,
            sweeps={op: tuple(values) for op, (_, values) in SWEEPS.items()},
            generation=PRESETS["paper"],
            preset="paper",
            hidden=(1024, 1024),
            batch_size=512,
            bc_steps=500_000,
            q_steps=2_000_000,
            pi_steps=100_000,
            multi_q_steps=200_000,
            eval_episodes=100,
            curve_every=10_000,
            diag_envs=("HalfCheetah-v5",),
            diag_every=5_000,
            mc_pairs=1_000,
            heldout_q_steps=1_000_000,
            heldout_algos=("iterative-revkl", "onestep-revkl"),
            scale="paper",
        )
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: OfflineMujocoConfig) -> list[Cell]:
    """One cell per (env, dataset kind, seed), the tasks innermost: the first cell of each
    task generates its data (SAC) while the other workers take the next task's, instead of
    waiting on the first task's lock."""
    return [
        Cell(id=f"{env}-{kind}-seed{s}", params={"env": env, "kind": kind}, seed=s)
        for kind in config.all_kinds()
        for s in range(config.seeds)
        for env in config.envs
    ]


BASE_RUN = SweepRun("onestep-easybcq", "M", 10)
"""The shared fit of every cell (beta_hat and Q^beta; Easy BCQ trains no policy)."""


def _offline_config(config: OfflineMujocoConfig, run: SweepRun) -> OfflineConfig:
    """The :class:`~frugalrl.offline.drivers.OfflineConfig` of one policy of a cell."""
    return sweep_config(
        run, config.preset, hidden=config.hidden, batch_size=config.batch_size,
        bc_steps=config.bc_steps, q_steps=config.q_steps, pi_steps=config.pi_steps,
        multi_q_steps=config.multi_q_steps, revkl_q=config.revkl_q,
        log_every=max(1, min(1000, config.pi_steps, config.curve_every, config.diag_every)),
    )  # fmt: skip


def _diagnosis(config: OfflineMujocoConfig, algo: str) -> DiagnosisPlan | None:
    """How a policy of ``algo`` is diagnosed on a diagnostic dataset (``None``: not)."""
    if algo not in config.diag_algos:
        return None
    curve = algo in config.heldout_curve_algos
    return DiagnosisPlan(every=config.diag_every, rollouts=config.mc_rollouts,
                         horizon=config.mc_horizon,
                         heldout_q_steps=config.independent_q_steps(),
                         heldout_final=curve or algo in config.heldout_algos,
                         heldout_curve=curve)  # fmt: skip


def _needs_heldout(config: OfflineMujocoConfig, kind: str) -> bool:
    """Whether some diagnosed run of ``kind`` gets an independently trained Q^pi."""
    wanted = {*config.heldout_algos, *config.heldout_curve_algos} & set(config.diag_algos)
    return any(r.algo in wanted and operator_of(r.algo).improves for r in config.runs(kind))


def data_fingerprint(gen: GenerateResult, kind: str, size: int) -> dict[str, float]:
    """The numbers that identify one generated data set: its size, its mean episode
    return, and the generator's random and expert returns (the score's references).

    Recorded in every cell, and compared with the run's finished cells of the same env and
    kind before training (:func:`~frugalrl.runner.shared_inputs.check_matches_finished`),
    so a continued run never mixes data regenerated on another machine.
    """
    return {
        "dataset_size": float(size),
        "dataset_return": float(gen.dataset_returns.get(kind, float("nan"))),
        "random_return": float(gen.references["random_return"]),
        "expert_return": float(gen.references["expert_return"]),
    }


def run_cell(config: OfflineMujocoConfig, cell: Cell, workdir: Path) -> Metrics:
    """Generate (or reuse) the data, train beta_hat and Q^beta once, then every policy."""
    env_id, kind = str(cell.params["env"]), str(cell.params["kind"])
    data_dir = None if config.data_dir is None else Path(config.data_dir) / env_id
    gen = generate(env_id, config.all_kinds(), seed=config.data_seed, out_dir=data_dir,
                   config=config.generation)  # fmt: skip
    ds = load_d4rl(gen.paths[kind])
    data = data_fingerprint(gen, kind, ds.size)
    check_matches_finished(workdir, f"{env_id}-{kind}-seed", data,
                           what=f"the {env_id} {kind} data")  # fmt: skip
    diag = config.diagnoses(env_id, kind) and "infos/qpos" in ds.extras
    heldout = (config.heldout_steps or ds.size) if diag and _needs_heldout(config, kind) else None
    shared = fit_shared(ds, env_id, _offline_config(config, BASE_RUN), cell.seed,
                        ref_min=float(gen.references["random_return"]),
                        ref_max=float(gen.references["expert_return"]),
                        kl_states=config.kl_states, mc_pairs=config.mc_pairs if diag else 0,
                        heldout_steps=heldout)  # fmt: skip
    out: Metrics = {**data, "datasets_cached": float(kind in gen.cached)}
    for i, run in enumerate(config.runs(kind)):
        got = fit_and_measure(shared, _offline_config(config, run), i,
                              episodes=config.eval_episodes, curve_every=config.curve_every,
                              diagnosis=_diagnosis(config, run.algo))  # fmt: skip
        out.update({f"{run.key}:{name}": value for name, value in got.items()})
    return out


EXPERIMENT = Experiment(
    name="offline-mujoco",
    summary="One-step vs multi-step vs iterative offline RL on generated MuJoCo data (Table 7.2).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
