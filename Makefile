# ristool: run `make help` for the targets.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TORCH_VERSION := 2.13.0
PROFILE ?= quick

.DEFAULT_GOAL := help
.PHONY: help install test test-all fuzz lint bench bench-quality bench-latency bench-scaling memory reproduce sensitivity size motion raytrace clean

help: ## list the targets
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-14s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@start=$$(date +%s); set -ex; \
	$(PYTHON) -m venv $(VENV); \
	$(BIN)/python -m pip install --quiet --upgrade pip; \
	$(BIN)/python -m pip install --quiet torch==$(TORCH_VERSION); \
	$(BIN)/python -m pip install --quiet -e '.[dev,rt]'; \
	$(BIN)/python -m ristool.beamforming.kernel_cache complex64 & warming=$$!; \
	$(BIN)/python -m ristool.beamforming.kernel_cache complex128; wait $$warming; \
	echo $$(( $$(date +%s) - start )) > $(VENV)/.install_s; touch $(STAMP)

install: $(STAMP) ## create .venv (torch $(TORCH_VERSION) first, then ristool editable with the dev and rt extras)

test: $(STAMP) ## run the default test suite (slow tests left out; deterministic) in two workers, with the ten slowest tests
	$(BIN)/python -m pytest -q --durations=10 -n 2 --dist loadgroup

test-all: $(STAMP) ## run every test, the slow ones included
	$(BIN)/python -m pytest -q -m ''

FUZZ_EXAMPLES ?= 1000
fuzz: $(STAMP) ## the property-based tests with fresh random examples, FUZZ_EXAMPLES (1000) each
	HYPOTHESIS_PROFILE=fuzz FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest -q -m fuzz

lint: $(STAMP) ## ruff and mypy
	$(BIN)/ruff check ristool tests
	$(BIN)/ruff format --check ristool tests
	$(BIN)/mypy ristool

bench: $(STAMP) ## speed of the batched paths (about 5 min on 2 cores): prints a table, writes results/bench/bench.csv
	$(BIN)/python -m ristool.bench speed

bench-quality: $(STAMP) ## the learners' time to 0.90 / 0.95 of manifold at the long budgets (about 13 min): results/bench/quality.csv
	$(BIN)/python -m ristool.bench quality

bench-latency: $(STAMP) ## every method's decision time against its quality, the unfolded policy trained and tested, manifold compiled and its restarts, the fast method (about 70 min)
	@set -e; for part in policy latency warm training channels floor compiled restarts fast; do $(BIN)/python -m ristool.bench latency --part $$part \
		--figure docs/latency.png --training-figure docs/policy_training.png --bench-csv results/bench/latency.csv; done
	$(BIN)/python -m ristool.bench latency --assemble BENCHMARKS.md --assemble docs/ablation.md

bench-scaling: $(STAMP) ## every method's time and peak memory per realization against N = 64-4,096, one thread; manifold's large-N setting against its defaults (about 13 min)
	$(BIN)/python -m ristool.bench scaling
	$(BIN)/python -m ristool.bench scaling --large-n
	$(BIN)/python -m ristool.bench scaling --assemble BENCHMARKS.md --assemble docs/model.md

memory: $(STAMP) ## peak memory of train and evaluate at Fig. 2's and Fig. 3's settings, each command in a process of its own (about 2 min on 2 cores): results/bench/memory.csv
	$(BIN)/python -m ristool.bench memory

# Budgets of `make reproduce` beyond the profile's. The quick profile runs AO to convergence on 6 draws at 5
# distances, both DDPG agents online on 4 draws of 100 steps at 10 distances, the population learner (method=es)
# online on 4 draws of 20,000 reward evaluations at the same 10 distances, the unfolded policy trained once per
# hop count over Fig. 2's distances (150 steps: its held-out fraction is flat after 100, docs/ablation.md) and
# then deciding every draw, and Fig. 3 as one episode per seed and learner (a curve is one run's steps): 600 steps
# for the DDPG agents, 600 ES steps (19,802 evaluations, about Table I's 20,000 steps) for es, 150 steps for the
# policy, so that everything takes under 15 minutes on 2 cores, install included; paper runs them whole (the
# policy, which the paper does not have, 5 episodes of 2,000 steps). The Fig. 2 learner sweeps solve no reference
# of their own: the claims read them against manifold's rows on the same draws.
POLICY_DISTANCES := 'method.train_distances_m=[2,4,6,8,10,12,14,16,18,20]'
POLICY_LAYERS_HOP1 := 6
POLICY_LAYERS_HOP2 := 8
ifeq ($(PROFILE),paper)
FIG2_AO := distance=1:20
FIG2_DDPG := distance=1:20 method.reference=null
FIG2_ES := distance=1:20 method.evaluations=200000 method.reference=null
FIG3_RUN :=
FIG3_ES_RUN :=
POLICY_RUN := profile.episodes=5 profile.steps_per_episode=2000 profile.checkpoint_every=2000
FIG3_SEEDS := 0:4
else
FIG2_AO := distance=4:20:4 profile.realizations=6
FIG2_DDPG := distance=2:20:2 profile.realizations=4 method.steps_per_episode=100 method.reference=null
FIG2_ES := distance=2:20:2 profile.realizations=4 method.reference=null
FIG3_RUN := profile.episodes=1 profile.steps_per_episode=600 profile.checkpoint_every=300
FIG3_ES_RUN := profile.episodes=1 profile.steps_per_episode=600 profile.checkpoint_every=200
POLICY_RUN := profile.episodes=1 profile.steps_per_episode=150 profile.checkpoint_every=150 method.validation_draws=16
FIG3_SEEDS := 0:2
endif
SWEEP = $(BIN)/ristool sweep profile=$(PROFILE)
TIMES := results/reproduce_times.csv
REPRODUCE_STAGES := 11
# each stage's wall time into $(TIMES); on a terminal also a line on stderr as each ends (quiet in a log)
TIMED = start=$$SECONDS; done=0; set -e; stage() { echo "$$1,$$((SECONDS - start))" >> $(TIMES); done=$$((done + 1)); \
	if [ -t 2 ]; then echo "make reproduce: stage $$done of $(REPRODUCE_STAGES), $$1, done in $$((SECONDS - start)) s" >&2; fi; \
	start=$$SECONDS; }
POLICY := results/models/unfolded_hop
# the policy's decision alone: method=unfolded's default climbs from it (docs/model.md, "The fast method")
PLAIN := method.climb_iterations=0
# the policy of hop count $(1) (its layers $(2)): trained over Fig. 2's distances, then swept over them; its
# fraction is read against manifold's rows on the same draws, so it solves no reference of its own
FIG2_POLICY_TRAIN = $(BIN)/ristool train profile=$(PROFILE) method=unfolded hop=$(1) method.layers=$(2) \
	$(POLICY_DISTANCES) $(POLICY_RUN) resume=true output_dir=$(POLICY)$(1)
FIG2_POLICY = $(call FIG2_POLICY_TRAIN,$(1),$(2)); \
	$(SWEEP) method=unfolded hop=$(1) method.layers=$(2) method.checkpoint=$(POLICY)$(1)/checkpoint.pt \
	method.reference=null $(PLAIN) distance=1:20 output_dir=results/fig2

reproduce: $(STAMP) ## both figures from nothing (PROFILE=quick|paper): sweeps into results/fig2 and results/fig3, then plots
	@mkdir -p results && echo "stage,wall_s" > $(TIMES)
	@$(TIMED); \
	$(SWEEP) method=zf distance=1:20 output_dir=results/fig2; stage fig2_zf; \
	$(SWEEP) method=manifold hop=1,2 distance=1:20 output_dir=results/fig2; stage fig2_manifold; \
	$(SWEEP) method=ao hop=1 $(FIG2_AO) output_dir=results/fig2; stage fig2_ao; \
	$(SWEEP) method=ddpg,ddpg_hybrid hop=1,2 $(FIG2_DDPG) output_dir=results/fig2; stage fig2_ddpg; \
	$(SWEEP) method=es hop=1,2 $(FIG2_ES) output_dir=results/fig2; stage fig2_es; \
	$(call FIG2_POLICY,1,$(POLICY_LAYERS_HOP1)); $(call FIG2_POLICY,2,$(POLICY_LAYERS_HOP2)); stage fig2_unfolded; \
	$(SWEEP) job=train method=ddpg,ddpg_hybrid system=fig3 pt=5,20,30 seed=$(FIG3_SEEDS) $(FIG3_RUN) \
		output_dir=results/fig3; stage fig3_train; \
	$(SWEEP) job=train method=es system=fig3 pt=5,20,30 seed=$(FIG3_SEEDS) $(FIG3_ES_RUN) \
		output_dir=results/fig3; stage fig3_es; \
	$(SWEEP) job=train method=unfolded system=fig3 pt=5,20,30 seed=$(FIG3_SEEDS) $(POLICY_RUN) \
		output_dir=results/fig3; stage fig3_unfolded; \
	$(MOTION_COLD); stage motion; \
	$(BIN)/ristool plot fig2; $(BIN)/ristool plot fig3; \
	$(BIN)/ristool plot fig3 --x evaluations --out results/figures/evaluations; $(BIN)/ristool plot motion; stage plots
	@$(BIN)/ristool report --update REPRODUCTION.md
	@echo "make reproduce, wall time by stage (s):"; \
	awk -F, 'NR > 1 { printf "  %-16s %6d\n", $$1, $$2; total += $$2 } END { printf "  %-16s %6d\n", "total", total }' $(TIMES); \
	if [ -f $(VENV)/.install_s ]; then echo "  install (of this .venv, once): $$(cat $(VENV)/.install_s) s"; fi

# The sensitivity study (REPRODUCTION.md): the 1 Gbit/s reach of ZF, one hop and two hops as each knob the paper
# leaves open varies, the others at the Fig. 2 defaults (KEY=a,b@KEY2=c: two keys of one sweep). complex128: at
# the far distances complex64 underflows. Finished jobs are skipped, so a rerun only adds what is new.
SENS := $(BIN)/ristool sweep profile=quick profile.realizations=4 precision=complex128 output_dir=results/sensitivity
SENS_DISTANCES := distance=2:20:2,25:60:5,70:200:15
SENS_KNOBS := scenario.user_clutter_db_per_m=0,1,2,3 scenario.last_ris=users,halfway,fixed \
	scenario.last_ris=fixed@scenario.last_ris_x_m=8,10,12,14,16 \
	system.ris_element_gain_dbi=10,17,24 system.noise_figure_db=5,10,15

sensitivity: $(STAMP) ## the reach-versus-knobs sweeps into results/sensitivity, then ristool plot sensitivity
	@set -e; for knob in $(SENS_KNOBS); do \
		$(SENS) method=zf hop=0 $${knob//@/ } $(SENS_DISTANCES); \
		$(SENS) method=manifold hop=1,2 $${knob//@/ } $(SENS_DISTANCES); \
	done; $(BIN)/ristool plot sensitivity

# Reach against surface size (docs/model.md, "Large surfaces"): ZF, one and two hops with manifold in its large-N
# setting, N = 64-4,096 per RIS, plane against spherical wavefronts on the same Rician (los) draws. complex128: at
# the far distances complex64 underflows.
SIZE := $(BIN)/ristool sweep profile=quick profile.realizations=4 precision=complex128 channel=los \
	channel.wavefront=plane,spherical elements=64,256,1024,4096 output_dir=results/size
SIZE_NEAR := distance=5,10,15,20,25,30,40,50,60
SIZE_MANIFOLD := method=manifold method.restarts=1 method.phase_steps=1 method.phase_step=aligned method.tolerance=1e-4

# two hops reach beyond 60 m: their curves go on to 200 m
size: $(STAMP) ## the reach-versus-surface-size sweeps into results/size, then ristool plot size (about 50 min)
	@set -e; $(SIZE) $(SIZE_NEAR) method=zf hop=0; $(SIZE) $(SIZE_NEAR) $(SIZE_MANIFOLD) hop=1,2; \
	$(SIZE) distance=80,100,130,160,200 $(SIZE_MANIFOLD) hop=2; $(BIN)/ristool plot size

# Users who move (docs/model.md, "Users who move"): sum rate against user speed at the Fig. 3 setting (5 W) and at
# Fig. 2's two hops (10 W), both at 10 m, each decision in force from its latency, measured here, until the next
# lands; 8 draws, two decisions scored per draw, over a sequence long enough for the slowest method. The policies
# are trained first, once (resume=true): on Fig. 3 with 4 layers, on Fig. 2 the two-hop model of make reproduce's
# Fig. 2 (8 layers, over 2-20 m; make reproduce has trained it by then); so is Table I's agent, 150 steps, used
# frozen (one actor pass a decision), its checkpoint found by the setting's name. es runs 2,000 reward evaluations a decision. make reproduce runs the cold
# decisions; make motion adds the warm ones (each from the last: manifold, es, the policy).
MOTION_SWEEP := $(BIN)/ristool sweep profile=quick profile.realizations=8 motion.duration_ms=20000 motion.decisions=2 \
	speed_m_s=0,0.1,0.3,1,3 output_dir=results/motion
MOTION_BOTH := system=fig2,fig3 hop=2 distance=10
MOTION_ES := method=es method.evaluations=2000 method.reference=null
MOTION_MODELS := results/models/motion
MOTION_FIG3_POLICY := method=unfolded method.layers=4 method.checkpoint=$(MOTION_MODELS)/fig3/checkpoint.pt method.reference=null \
	$(PLAIN)
MOTION_FIG2_POLICY := method=unfolded method.layers=$(POLICY_LAYERS_HOP2) method.checkpoint=$(POLICY)2/checkpoint.pt \
	method.reference=null $(PLAIN)
MOTION_TABLE1 := method=ddpg method.checkpoint='$(MOTION_MODELS)/table1_$${system.name}/checkpoint.pt' \
	method.online=false method.steps_per_episode=1
MOTION_TRAIN := $(BIN)/ristool train profile=quick resume=true hop=2 distance=10
MOTION_COLD = $(MOTION_SWEEP) $(MOTION_BOTH) method=zf,manifold; $(MOTION_SWEEP) $(MOTION_BOTH) $(MOTION_ES); \
	$(MOTION_TRAIN) system=fig3 method=unfolded method.layers=4 $(POLICY_RUN) method.reference=null \
		output_dir=$(MOTION_MODELS)/fig3; \
	for s in fig3 fig2; do $(MOTION_TRAIN) system=$$s method=ddpg profile.episodes=1 profile.steps_per_episode=150 \
		profile.checkpoint_every=150 method.reference=null output_dir=$(MOTION_MODELS)/table1_$$s; done; \
	$(MOTION_SWEEP) system=fig3 hop=2 distance=10 $(MOTION_FIG3_POLICY); \
	$(MOTION_SWEEP) system=fig2 hop=2 distance=10 $(MOTION_FIG2_POLICY); $(MOTION_SWEEP) $(MOTION_BOTH) $(MOTION_TABLE1)
MOTION_WARM = $(MOTION_SWEEP) $(MOTION_BOTH) method=manifold motion.warm_start=true; \
	$(MOTION_SWEEP) $(MOTION_BOTH) $(MOTION_ES) motion.warm_start=true; \
	$(MOTION_SWEEP) system=fig3 hop=2 distance=10 $(MOTION_FIG3_POLICY) motion.warm_start=true; \
	$(MOTION_SWEEP) system=fig2 hop=2 distance=10 $(MOTION_FIG2_POLICY) motion.warm_start=true
# The ray-traced study (docs/model.md, "Ray-traced scenes"): Fig. 2's schemes in Sionna RT's street canyon
# (channel=raytraced, its defaults) beside Rayleigh on the same placements, 8 draws at 2-20 m (es: 4); the policy
# trained on Rayleigh (make reproduce's, trained here if absent) and the one trained on the scene's own drops, each
# deciding unseen draws; then the figure, what one traced realization costs, and claim 9.
RAYTRACE_SWEEP := $(BIN)/ristool sweep profile=quick distance=2:20:2 output_dir=results/raytrace
RAYTRACE_BOTH := channel=raytraced,rayleigh profile.realizations=8
SCENE_POLICY := results/models/unfolded_scene_hop
SCENE_POLICY_TRAIN = $(BIN)/ristool train profile=quick method=unfolded hop=$(1) method.layers=$(2) channel=raytraced \
	$(POLICY_DISTANCES) $(POLICY_RUN) resume=true output_dir=$(SCENE_POLICY)$(1)
RAYTRACE_POLICY = $(call FIG2_POLICY_TRAIN,$(1),$(2)); $(call SCENE_POLICY_TRAIN,$(1),$(2)); \
	$(RAYTRACE_SWEEP) method=unfolded hop=$(1) method.layers=$(2) method.reference=null $(PLAIN) $(RAYTRACE_BOTH) \
	method.checkpoint=$(POLICY)$(1)/checkpoint.pt; \
	$(RAYTRACE_SWEEP) method=unfolded hop=$(1) method.layers=$(2) method.reference=null $(PLAIN) channel=raytraced \
	profile.realizations=8 method.checkpoint=$(SCENE_POLICY)$(1)/checkpoint.pt

raytrace: $(STAMP) ## Fig. 2's schemes in a ray-traced street canyon beside Rayleigh on the same placements: results/raytrace, docs/raytrace.png, the tracing cost, claim 9 (about 15 min)
	@set -e; start=$$SECONDS; \
	$(RAYTRACE_SWEEP) method=zf $(RAYTRACE_BOTH); \
	$(RAYTRACE_SWEEP) method=manifold hop=1,2 $(RAYTRACE_BOTH); \
	$(RAYTRACE_SWEEP) method=es hop=1,2 channel=raytraced,rayleigh profile.realizations=4 method.reference=null; \
	$(call RAYTRACE_POLICY,1,$(POLICY_LAYERS_HOP1)); $(call RAYTRACE_POLICY,2,$(POLICY_LAYERS_HOP2)); \
	$(BIN)/ristool plot raytrace && cp results/figures/raytrace.png docs/raytrace.png; \
	$(BIN)/python -m ristool.bench raytrace; \
	$(BIN)/python -m ristool.bench raytrace --assemble BENCHMARKS.md --assemble docs/model.md; \
	$(BIN)/ristool report --update docs/model.md; \
	echo "make raytrace: $$((SECONDS - start)) s"

motion: $(STAMP) ## sum rate against user speed, each decision after its measured latency, cold and warm: results/motion, ristool plot motion, the latency a moving user needs, on every channel model, and the trackers (about 30 min)
	@set -e; $(call FIG2_POLICY_TRAIN,2,$(POLICY_LAYERS_HOP2)); $(MOTION_COLD); $(MOTION_WARM); $(BIN)/ristool plot motion; \
	$(BIN)/python -m ristool.bench motion --policy $(MOTION_MODELS)/fig3/checkpoint.pt; \
	$(BIN)/python -m ristool.bench motion --channels --figure docs/motion_channels.png; \
	$(BIN)/python -m ristool.bench motion --tracking --policy $(MOTION_MODELS)/fig3/checkpoint.pt; \
	$(BIN)/python -m ristool.bench motion --assemble docs/model.md; $(BIN)/ristool report --update docs/model.md

clean: ## remove .venv, caches and everything under results/ except its README
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache .hypothesis *.egg-info
	find results -mindepth 1 ! -name README.md -exec rm -rf {} +
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
