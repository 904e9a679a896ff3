# Thin wrapper around CMake. `make test` and `make demo` work as the first command on a fresh Debian 12 machine.
BUILD      ?= build
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=
PYTHON_ENV := .venv
DEPS_STAMP := $(BUILD)/.deps-stamp

.PHONY: all deps build test test-asan test-aarch64 test-llm bench demo reproduce fuzz fuzz-run format format-check clean help train train-parse \
        server-deps test-server

all: build

help:
	@echo "make deps       install system packages and the test Python env (idempotent)"
	@echo "make            build Release into $(BUILD)/ (Ninja)"
	@echo "make test       run the whole test suite (CTest)"
	@echo "make test-asan  run the suite under ASan+UBSan ($(ASAN_BUILD)/)"
	@echo "make test-aarch64  cross-build the core modules for aarch64, run their unit tests under qemu (build-aarch64/)"
	@echo "make test-llm   partparse --llm against a local llama.cpp server (first run builds it, ~8 min)"
	@echo "make bench      run the benchmarks; writes $(BUILD)/bench/results.json"
	@echo "make train      train motiongen's six part models and fuse's fusion network into data/models/ (docs/motion.md)"
	@echo "make train-parse  train partparse's part-motion head into data/parse/ (python3-torch; ~5 min)"
	@echo "make demo       five prompts, text -> posed, refined, animated Gaussian humans -> out/demo/index.html (CPU, ~3 min)"
	@echo "make reproduce  our analogues of the seed papers' tables -> out/report/report.md (REPRODUCE_QUICK=1: reduced)"
	@echo "make fuzz       build the libFuzzer harnesses with clang ($(FUZZ_BUILD)/) and run each briefly"
	@echo "make format     clang-format the tracked C++ sources in place; make format-check only checks (CI)"
	@echo "make server-deps  the reference model server's Python env (server/.venv, Debian torch; ~2 min)"
	@echo "make test-server  the reference OIP server with tiny in-code models, over loopback HTTP (server/tests)"

$(DEPS_STAMP): scripts/install-deps.sh scripts/setup-python.sh scripts/requirements-test.txt scripts/fetch-minilm.sh
	bash scripts/install-deps.sh
	bash scripts/setup-python.sh $(PYTHON_ENV)
	bash scripts/fetch-minilm.sh
	@mkdir -p $(BUILD) && touch $@

deps: $(DEPS_STAMP)

$(BUILD)/build.ninja: CMakeLists.txt $(DEPS_STAMP)
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

build: $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

test-asan: $(DEPS_STAMP)
	cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Asan -DGH_BUILD_BENCH=OFF $(CMAKE_ARGS)
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --test-dir $(ASAN_BUILD) --output-on-failure -j $(JOBS) $(ASAN_CTEST_ARGS)

# The core modules (GH_CORE_ONLY) cross-compiled for aarch64, unit tests under qemu; installs its cross packages.
test-aarch64: $(DEPS_STAMP)
	bash scripts/test-aarch64.sh build-aarch64

bench: build
	bash bench/run.sh $(BUILD)

demo: build
	bash scripts/demo.sh $(BUILD) out/demo

reproduce: build
	bash scripts/reproduce.sh $(BUILD) out/report

fuzz: $(DEPS_STAMP)
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Debug -DGH_BUILD_FUZZ=ON \
	  -DGH_BUILD_TESTS=OFF -DGH_BUILD_BENCH=OFF $(CMAKE_ARGS)
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target npz_fuzz ply_fuzz cameras_json_fuzz safetensors_fuzz \
	  http_header_fuzz oip_fuzz llm_answer_fuzz
	bash tests/fuzz/run.sh $(FUZZ_BUILD) $${FUZZ_RUNS:-20000}

# Every tracked C++ source but the generated Unicode tables (scripts/make_unicode_tables.py writes those).
CXX_SOURCES = $(shell git ls-files '*.cpp' '*.h' '*.inc' | grep -v '^lib/text/unicode_tables.inc$$')

format:
	clang-format -i $(CXX_SOURCES)

format-check:
	clang-format --dry-run -Werror $(CXX_SOURCES)

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD)

# Not part of `make test`: builds llama-cpp-python into build/llm-venv and serves a 253 MB model locally.
test-llm: build
	bash scripts/test-llm.sh $(BUILD)

# The reference model server (server/README.md): its own venv, never part of `make deps`.
SERVER_VENV  := server/.venv
SERVER_STAMP := $(SERVER_VENV)/.deps-stamp

$(SERVER_STAMP): scripts/setup-server.sh server/requirements.txt server/requirements-test.txt \
                 server/requirements-mlserver.txt server/constraints.txt
	bash scripts/setup-server.sh $(SERVER_VENV)
	@touch $@

server-deps: $(SERVER_STAMP)

test-server: $(SERVER_STAMP)
	cd server && HF_HUB_OFFLINE=1 $(abspath $(SERVER_VENV))/bin/python -m pytest -q -p no:cacheprovider tests

# The default motiongen / fuse weights (docs/motion.md): the embedded corpus's train split, the six part models
# two at a time (separate processes: gradient isolation), then the fusion network. Not part of `make test`.
MODELS       ?= data/models
TRAIN_DIR    ?= $(BUILD)/train
TRAIN_COUNT  ?= 100000
TRAIN_FLAGS  ?= --ae-steps 1000 --dm-steps 2500 --batch 128
FUSE_FLAGS   ?= --steps 1500 --batch 128 --max-samples 20000
TRAIN_PARTS  := head left_arm right_arm torso left_leg right_leg

train: $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS) --target motiongen fuse
	@mkdir -p $(TRAIN_DIR) $(MODELS)
	$(BUILD)/tools/motiongen/motiongen corpus --synthetic --count $(TRAIN_COUNT) --seed 0 --split train \
	  -o $(TRAIN_DIR)/corpus.npz
	$(MAKE) -j2 $(addprefix train-part-,$(TRAIN_PARTS))
	nice $(BUILD)/tools/fuse/fuse train --corpus $(TRAIN_DIR)/corpus.npz --out $(MODELS) --threads 1 $(FUSE_FLAGS)

# partparse's part-motion head (docs/tools/partparse.md): the labelled prompts of data/parse/labelled/, the
# free-form sets and 2,000 corpus sentences (with left/right mirrors) -> MiniLM token states -> the head's
# weights and the C++ check's golden logits. Needs Debian's python3-torch (apt-get install python3-torch).
PARSE_TRAIN_DIR ?= $(BUILD)/parse-train
PARSE_TRAIN_FLAGS ?= --epochs 25 --ensemble 5
# Free-form sets A-E; set F (freeform_prompts_f.json) is the shipped head's blind measurement, not trained on.
PARSE_TRAIN_SETS  := tests/parse/freeform_prompts.json $(foreach x,b c d e,tests/parse/freeform_prompts_$(x).json)
train-parse: $(BUILD)/build.ninja
	@/usr/bin/python3 -c "import torch" 2>/dev/null || { echo "train-parse needs python3-torch: apt-get install python3-torch" >&2; exit 1; }
	cmake --build $(BUILD) -j $(JOBS) --target motiongen partparse-features
	@mkdir -p $(PARSE_TRAIN_DIR)
	$(BUILD)/tools/motiongen/motiongen corpus --synthetic --count 20000 --seed 0 --split train \
	  -o $(PARSE_TRAIN_DIR)/corpus.npz
	/usr/bin/python3 scripts/train_part_motion.py prepare data/parse/labelled/*.json $(PARSE_TRAIN_SETS) \
	  --corpus $(PARSE_TRAIN_DIR)/corpus.npz --corpus-count 2000 -o $(PARSE_TRAIN_DIR)/prepared.json
	$(BUILD)/tools/partparse/partparse-features -o $(PARSE_TRAIN_DIR)/features.npz $(PARSE_TRAIN_DIR)/prepared.json
	/usr/bin/python3 scripts/train_part_motion.py train --features $(PARSE_TRAIN_DIR)/features.npz \
	  --prepared $(PARSE_TRAIN_DIR)/prepared.json $(PARSE_TRAIN_FLAGS) --out data/parse/part_motion.safetensors \
	  --golden tests/parse/part_motion_golden.json --report $(PARSE_TRAIN_DIR)/report.json

train-part-%:
	nice $(BUILD)/tools/motiongen/motiongen train --corpus $(TRAIN_DIR)/corpus.npz --part $* --out $(MODELS) \
	  --threads 1 $(TRAIN_FLAGS)
