# pomrl: `make help` lists the targets. Make variables become Hydra overrides: `make train opp=static k=3`.
SHELL := /bin/bash
.DEFAULT_GOAL := help
VENV ?= .venv
PY := $(VENV)/bin/python
# the torch requirement installed first; the default takes the CPU wheel that lies on this machine's disk
TORCH_SPEC ?= torch==2.13.0
STAMP := $(VENV)/.installed

# paper aliases and run knobs (empty = the config's default); `make train` trains src/pomrl/conf/variant/$(variant).yaml
variant ?= fast_student_15min
opp ?=
k ?=
rollouts ?=
seed ?=
EXP ?=
RUN ?=
RESUME ?=
CKPT ?=
GIF ?=
NAME ?=
TEACHER ?=
ARGS ?=
OVR = $(if $(opp),opp=$(opp)) $(if $(k),k=$(k)) $(if $(rollouts),rollouts=$(rollouts)) $(if $(seed),seed=$(seed))

help: ## list the targets
	@grep -hE '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*?## "}{printf "  \033[36m%-12s\033[0m %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "$(TORCH_SPEC)"
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

install: $(STAMP) ## make .venv: the CPU torch wheel first (TORCH_SPEC=...), then pomrl with its dev extra

test: $(STAMP) ## run the default test suite (not the `slow` tests)
	$(PY) -m pytest -q $(ARGS)

test-all: $(STAMP) ## run every test, the slow ones included
	$(PY) -m pytest -q -m "slow or not slow" $(ARGS)

lint: $(STAMP) ## ruff check + format check
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/ruff format --check src tests

format: $(STAMP) ## ruff format + autofix
	$(VENV)/bin/ruff format src tests
	$(VENV)/bin/ruff check --fix src tests

bench: $(STAMP) ## speed figures: table on stdout, JSON in bench.json (ARGS="--only sim")
	$(PY) -m pomrl.bench --json bench.json $(ARGS)

conformance: $(STAMP) ## replay the bundled reference traces through the simulator and SimpleAgent
	$(PY) -m pomrl.sim.conformance $$(ls tests/data/*.jsonl.gz | grep -v decisions)
	$(PY) -m pomrl.agents.conformance tests/data/simple_agent_decisions.jsonl.gz

train: $(STAMP) ## train the recipe (variant=fast_student_15min, 15 min; evaluated with no filter): make train [opp=simple k=1 seed=1 variant=paper_pi_a3c_r75 ARGS="..."]
	$(PY) -m pomrl.train variant=$(variant) $(OVR) $(ARGS)

distill: $(STAMP) ## teach a filtered policy to act without the filter: make distill TEACHER=runs/<run> [ARGS="time_limit_s=1800 seed=1"]
	$(PY) -m pomrl.distill teacher=$(TEACHER) $(ARGS)

UNFILTERED = runs/unfiltered_static_s$(or $(seed),0)
unfiltered: $(STAMP) ## an agent that acts with no filter vs Static, ~57 min: filtered A3C (10 min), then 45 min of make distill
	$(PY) -m pomrl.train variant=fast_static time_limit_s=600 $(OVR) hydra.run.dir=$(UNFILTERED)/teacher
	$(PY) -m pomrl.distill teacher=$(UNFILTERED)/teacher seed=$(or $(seed),0) rounds=16 time_limit_s=2700 hydra.run.dir=$(UNFILTERED)/student $(ARGS)

SEARCH_DISTILL = runs/search_distill_simple_s$(or $(seed),0)
SEARCH_DISTILL_ARGS = teacher=mcts opp=simple seed=$(or $(seed),0) rounds=30 states_per_round=50000 steps_per_round=1000 time_limit_s=3600
search-distill: $(STAMP) ## an agent that acts with no filter vs SimpleAgent, ~61 min: 60 min of DAgger from the UCT player (teacher=mcts)
	$(PY) -m pomrl.distill $(SEARCH_DISTILL_ARGS) hydra.run.dir=$(SEARCH_DISTILL) $(ARGS)

SEARCH_RECIPE = runs/search_recipe_simple_s$(or $(seed),0)
FINETUNE_SIMPLE = $(PY) -m pomrl.train variant=fast_finetune opp=simple seed=$(or $(seed),0)
search-recipe: $(STAMP) ## the whole recipe vs SimpleAgent, no filter, ~112 min: 60 min of search-distill, 40 of A3C, 10 at entropy 0.001 [ARGS: for the last piece]
	$(PY) -m pomrl.distill $(SEARCH_DISTILL_ARGS) hydra.run.dir=$(SEARCH_RECIPE)/student
	$(FINETUNE_SIMPLE) init=$(SEARCH_RECIPE)/student time_limit_s=2400 eval_every_s=1200 hydra.run.dir=$(SEARCH_RECIPE)/finetune
	$(FINETUNE_SIMPLE) init=$(SEARCH_RECIPE)/finetune algo.entropy_coeff=0.001 time_limit_s=600 eval_every_s=150 hydra.run.dir=$(SEARCH_RECIPE)/entropy001 $(ARGS)

evaluate: $(STAMP) ## evaluate an agent: make evaluate ARGS="agent=mcts opp=simple games=200"
	$(PY) -m pomrl.evaluate $(OVR) $(ARGS)

sweep: $(STAMP) ## run a paper figure's sweep: make sweep EXP=fig3a [RESUME=multirun/fig3a/<time>]
	$(PY) -m pomrl.train -m +experiment=$(EXP) $(if $(RESUME),hydra.sweep.dir=$(RESUME) resume=auto) $(ARGS)

plot: $(STAMP) ## plot a sweep: make plot RUN=multirun/...
	$(PY) -m pomrl.plot run=$(RUN) $(ARGS)

report: $(STAMP) ## the per-seed rows of a results table: make report RUN=docs/runs/... ARGS="at=1,5,10"
	$(PY) -m pomrl.report run=$(RUN) $(ARGS)

ship: $(STAMP) ## ship a run's policy as models/NAME.pt + model card: make ship RUN=runs/... NAME=pi_a3c_static
	$(PY) -m pomrl.ship $(RUN) $(NAME) $(ARGS)

play: $(STAMP) ## watch a game: make play CKPT=path/to/checkpoint [GIF=game.gif]
	$(PY) -m pomrl.play $(if $(CKPT),agent=checkpoint ckpt=$(CKPT)) $(if $(GIF),gif=$(GIF)) $(OVR) $(ARGS)

clean-numba: ## delete numba's compiled caches (needed after editing a compiled function that others call)
	find src tests -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-numba ## remove caches (keeps .venv and runs)
	rm -rf .pytest_cache .ruff_cache .hypothesis build src/*.egg-info
	find . -name __pycache__ -prune -exec rm -rf {} +

.PHONY: help install test test-all lint format bench conformance train distill unfiltered search-distill search-recipe evaluate sweep plot report ship play clean clean-numba
