# sphbench: `make test` and `make sweep` set everything up themselves
# (system check, .venv with the pinned requirements, the C build).

CC ?= gcc
ifeq ($(origin CC),default)
CC := gcc
endif
CXX ?= g++
ifeq ($(origin CXX),default)
CXX := g++
endif
PYTHON ?= python3
CFLAGS_COMMON := -std=c11 -D_DEFAULT_SOURCE -O3 -march=native -fno-math-errno -fopenmp -Wall -Wextra -Wshadow
LDLIBS := -lm
COMPILER_ID := $(CC) $(shell $(CC) -dumpfullversion 2>/dev/null)
BUILD_DEFINES = -DSPH_COMPILER='"$(COMPILER_ID)"' -DSPH_CFLAGS='"$(strip $(CFLAGS_COMMON) $(1))"'

CORE_SOURCES := $(wildcard variants/core/*.c)
# Each physics scheme's folder (variants/schemes/<name>/, docs/adding-a-scheme.md).
SCHEME_SOURCES := $(wildcard variants/schemes/*/*.c)
VARIANT_SOURCES := $(wildcard variants/*.c)
LIBRARY_SOURCES := $(CORE_SOURCES) $(SCHEME_SOURCES) $(VARIANT_SOURCES)
# The driver by role: options (the one flag table), record (the JSON line),
# main (set-up, the step loop, exit codes) and their helpers.
DRIVER_SOURCES := $(wildcard variants/driver/*.c)

float_FLAGS :=
double_FLAGS := -DSPH_DOUBLE
# ASan + UBSan builds of both precisions (make sanitize): no optimisation that
# hides a frame, every UBSan finding fatal.
SANITIZE := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
asan-float_FLAGS := $(SANITIZE)
asan-double_FLAGS := -DSPH_DOUBLE $(SANITIZE)

VENV := .venv
VENV_STAMP := $(VENV)/.installed
SWEEP ?= quick
ACCURACY ?= quick
SKIN ?= quick
LADDER ?= quick
PYSPH ?= auto
PEERS ?= quick
PEERS_FLAGS ?=

.PHONY: all test sweep report bench accuracy peers skin ladder stress sanitize slurm-test fuzz fuzz-system clean system venv compare perf-check
# Keep the object files of the C test programs (make would delete them as intermediates).
.SECONDARY:
PROGRAMS := bin/sph bin/sph-double build/tests/npy_roundtrip build/tests/npy_roundtrip-double \
     build/tests/test_bins build/tests/test_bins-double build/tests/test_traits \
     build/tests/test_traits-double build/tests/test_lists build/tests/test_lists-double \
     build/tests/npy_fuzz_replay \
     build/tests/npy_fuzz_replay-double
# The C build on every core: each pair-term subset of every variant is its own
# function (core/kernel.h), so a fresh build is many compiles. Only this step
# is parallel, so the system check and the venv still come first.
JOBS := $(shell nproc 2>/dev/null || echo 2)
all: system
	@$(MAKE) --no-print-directory -j$(JOBS) $(PROGRAMS)

# One library per precision, so the benchmarks and the tests link exactly the
# code the driver runs.
define precision_rules
build/$(1)/%.o: variants/%.c
	@mkdir -p $$(dir $$@)
	$$(CC) $$(CFLAGS_COMMON) $$($(1)_FLAGS) -MMD -MP -c $$< -o $$@

build/$(1)/driver/%.o: variants/driver/%.c
	@mkdir -p $$(dir $$@)
	$$(CC) $$(CFLAGS_COMMON) $$($(1)_FLAGS) -Ivariants -MMD -MP -c $$< -o $$@

# The JSON line records the compiler and flags of its build.
build/$(1)/driver/record.o: variants/driver/record.c
	@mkdir -p $$(dir $$@)
	$$(CC) $$(CFLAGS_COMMON) $$($(1)_FLAGS) -Ivariants $$(call BUILD_DEFINES,$$($(1)_FLAGS)) -MMD -MP -c $$< -o $$@

build/$(1)/fuzz/%.o: tests/fuzz/%.c
	@mkdir -p $$(dir $$@)
	$$(CC) $$(CFLAGS_COMMON) $$($(1)_FLAGS) -Ivariants -MMD -MP -c $$< -o $$@

build/$(1)/tests/%.o: tests/c/%.c
	@mkdir -p $$(dir $$@)
	$$(CC) $$(CFLAGS_COMMON) $$($(1)_FLAGS) -Ivariants -MMD -MP -c $$< -o $$@

build/$(1)/libsph.a: $(patsubst variants/%.c,build/$(1)/%.o,$(LIBRARY_SOURCES))
	@rm -f $$@
	ar rcs $$@ $$^
endef
$(eval $(call precision_rules,float))
$(eval $(call precision_rules,double))
$(eval $(call precision_rules,asan-float))
$(eval $(call precision_rules,asan-double))

bin/sph-asan: $(patsubst variants/%.c,build/asan-float/%.o,$(DRIVER_SOURCES)) build/asan-float/libsph.a
	@mkdir -p bin
	$(CC) $(CFLAGS_COMMON) $(SANITIZE) $^ $(LDLIBS) -o $@

bin/sph-asan-double: $(patsubst variants/%.c,build/asan-double/%.o,$(DRIVER_SOURCES)) build/asan-double/libsph.a
	@mkdir -p bin
	$(CC) $(CFLAGS_COMMON) $(SANITIZE) $^ $(LDLIBS) -o $@

bin/sph: $(patsubst variants/%.c,build/float/%.o,$(DRIVER_SOURCES)) build/float/libsph.a
	@mkdir -p bin
	$(CC) $(CFLAGS_COMMON) $^ $(LDLIBS) -o $@

# The kernel microbenchmarks (Google Benchmark, from Debian's libbenchmark-dev),
# linking the very library the driver runs; its JSON context records the
# library's compiler and flags, as the driver's JSON line does. bench_machine.cc
# adds the roofline's triad bandwidth and peak flop-rate benchmarks (docs/roofline.md).
CXXFLAGS_BENCH := -std=c++17 -O3 -march=native -fno-math-errno -fopenmp -Wall -Wextra
BENCH_SOURCES := variants/bench/bench_kernels.cc variants/bench/bench_machine.cc
bin/sph-bench: $(BENCH_SOURCES) build/float/libsph.a | system all
	@mkdir -p bin
	$(CXX) $(CXXFLAGS_BENCH) -Ivariants $(call BUILD_DEFINES,$(float_FLAGS)) \
		-DSPH_BENCH_COMPILER='"$(CXX) $(shell $(CXX) -dumpfullversion 2>/dev/null)"' \
		-DSPH_BENCH_FLAGS='"$(CXXFLAGS_BENCH)"' $(BENCH_SOURCES) build/float/libsph.a \
		-lbenchmark -lpthread -lm -o $@

bin/sph-double: $(patsubst variants/%.c,build/double/%.o,$(DRIVER_SOURCES)) build/double/libsph.a
	@mkdir -p bin
	$(CC) $(CFLAGS_COMMON) $^ $(LDLIBS) -o $@

# C test programs, one per precision, run by pytest (tests/test_npy.py, tests/test_variants.py).
build/tests/%: build/float/tests/%.o build/float/libsph.a
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_COMMON) $^ $(LDLIBS) -o $@

build/tests/%-double: build/double/tests/%.o build/double/libsph.a
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_COMMON) $^ $(LDLIBS) -o $@

# The NPY fuzz target's verdict over files, without libFuzzer (tests/test_fuzz.py).
build/tests/npy_fuzz_replay: build/float/tests/npy_fuzz_replay.o build/float/fuzz/npy_fuzz.o build/float/libsph.a
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_COMMON) $^ $(LDLIBS) -o $@

build/tests/npy_fuzz_replay-double: build/double/tests/npy_fuzz_replay.o build/double/fuzz/npy_fuzz.o build/double/libsph.a
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_COMMON) $^ $(LDLIBS) -o $@

# libFuzzer on the NPY reader (clang from Debian, installed by the set-up where
# it can be), each precision FUZZ_SECONDS, new inputs kept in tests/fuzz/npy/;
# then the property tests of the scene parser and the driver's flags with many
# more examples (hypothesis, the "fuzz" profile).
FUZZ_SECONDS ?= 60
FUZZ_CC ?= clang
FUZZ_FLAGS := -std=c11 -D_DEFAULT_SOURCE -O1 -g -fsanitize=fuzzer,address,undefined -Ivariants
build/fuzz/npy_fuzzer-%: tests/fuzz/npy_fuzz.c $(LIBRARY_SOURCES) | fuzz-system
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_FLAGS) $(if $(filter double,$*),-DSPH_DOUBLE) tests/fuzz/npy_fuzz.c $(LIBRARY_SOURCES) -lm -o $@

fuzz-system:
	@tools/ensure-system.sh --optional clang
	@command -v $(FUZZ_CC) >/dev/null || { echo "sphbench: make fuzz needs clang (Debian: apt-get install clang)" >&2; exit 1; }

fuzz: $(VENV_STAMP) all build/fuzz/npy_fuzzer-float build/fuzz/npy_fuzzer-double
	@mkdir -p build/fuzz/new
	build/fuzz/npy_fuzzer-float -max_total_time=$(FUZZ_SECONDS) -max_len=4096 build/fuzz/new tests/fuzz/npy
	build/fuzz/npy_fuzzer-double -max_total_time=$(FUZZ_SECONDS) -max_len=4096 build/fuzz/new tests/fuzz/npy
	build/fuzz/npy_fuzzer-float -merge=1 tests/fuzz/npy build/fuzz/new
	HYPOTHESIS_PROFILE=fuzz $(VENV)/bin/python -m pytest -n 2 tests/test_fuzz.py tests/test_properties.py

-include $(shell find build -name '*.d' 2>/dev/null)

system:
	@tools/ensure-system.sh

# The pinned packages, then the harness itself, editable: the `sphbench` command.
$(VENV_STAMP): requirements.txt pyproject.toml
	@tools/ensure-system.sh
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
	$(VENV)/bin/pip install --quiet --disable-pip-version-check --no-deps --editable .
	@touch $@

venv: $(VENV_STAMP)

test: system $(VENV_STAMP) all bin/sph-bench
	$(VENV)/bin/python -m pytest -n 2 tests

# The main job: the n sweep, the thread sweep and the effect sweep of every
# variant, each a new study folder in results/, then the report regenerated
# from them (--newest: these, not the ones results/baseline.toml pins;
# `sphbench baseline set FOLDER...` pins them for `make report`).
sweep: $(VENV_STAMP) all
	$(VENV)/bin/python -m harness sweep-n --preset $(SWEEP)
	$(VENV)/bin/python -m harness sweep-threads --preset $(SWEEP)
	$(VENV)/bin/python -m harness sweep-effects --preset $(SWEEP)
	$(VENV)/bin/python -m harness report --newest n_sweep,thread_sweep,effect_sweep --readme README.md

# Every kernel of every variant under Google Benchmark, with repetitions,
# aggregates and random interleaving; JSON into results/bench-<time>/, then
# ingested into the same long format and metadata as the sweeps.
BENCH_FLAGS ?= --benchmark_repetitions=5 --benchmark_enable_random_interleaving=true --benchmark_min_time=0.1
bench: system $(VENV_STAMP) all bin/sph-bench
	$(VENV)/bin/python -m harness bench -- $(BENCH_FLAGS)

# What accuracy costs in time: every case and knob to its physical time, a
# study folder results/accuracy-<UTC time>/ (ACCURACY=quick or full), then
# the report and README's accuracy summary redrawn from the newest studies.
# Where `make peers` has installed PySPH, its own dam break, drop and
# Taylor-Green vortex (wcsph and edac) run beside them (PYSPH=auto; the quick
# preset then took 13 minutes here, accuracy-20261218T182016Z; the full one
# took about 70 before the vortex, which adds about half an hour); PYSPH=no
# leaves them out, PYSPH=yes fails without PySPH.
accuracy: $(VENV_STAMP) all
	@tools/ensure-system.sh --optional ffmpeg
	$(VENV)/bin/python -m harness accuracy --preset $(ACCURACY) --pysph $(PYSPH)
	$(VENV)/bin/python -m harness report --newest accuracy --readme README.md

# The optimisation ladder in one study (docs/harness.md, sweep-ladder): every
# O(n) variant on both dam breaks, developed untimed first, on 1 and 2
# threads, interleaved (LADDER=quick, n = 38809, about 10 minutes; LADDER=full,
# n = 165649), then the report redrawn with its ladder section. VARIANTS=a,b
# ladders those alone, with BASE_VARIANT=a the verdict of each against it
# (docs/adding-a-variant.md, "Measure it"), and leaves the report alone: a
# ladder of a few variants is a measurement, not the report's ladder.
ladder: $(VENV_STAMP) all
	$(VENV)/bin/python -m harness sweep-ladder --preset $(LADDER) $(if $(VARIANTS),--variants $(VARIANTS)) \
		$(if $(BASE_VARIANT),--base-variant $(BASE_VARIANT))
	$(if $(VARIANTS),,$(VENV)/bin/python -m harness report --newest ladder --readme README.md)

# What a Verlet list's skin costs and buys (docs/harness.md, sweep-skin): every
# variant with skinned lists on both dam breaks, developed untimed first, at
# each skin (SKIN=quick, n = 9801, a few minutes; SKIN=full, n = 165649), then
# the report redrawn with its "Verlet skin" section.
skin: $(VENV_STAMP) all
	$(VENV)/bin/python -m harness sweep-skin --preset $(SKIN)
	$(VENV)/bin/python -m harness report --newest skin_sweep --readme README.md

# sphbench's wcsph dam break beside PySPH's dam_break_2d example (docs/peers.md):
# PySPH 1.0b2 and its dependencies, all pinned in requirements-peers.txt, built
# into the main venv (it builds against its numpy 2.4.6) by tools/ensure-peers.sh,
# which says in one line why when it cannot; then the study (PEERS=quick, about
# 4 minutes, PEERS=full, about 12, or PEERS=large, n = 103740, about 3;
# PEERS_FLAGS adds options, e.g. "--precision double --variant verlet", "--dx 0.03
# --repetitions 1") and the report. make test never needs PySPH.
PEERS_STAMP := $(VENV)/.peers-installed
$(PEERS_STAMP): requirements-peers.txt $(VENV_STAMP)
	@tools/ensure-peers.sh $(VENV)

peers: system $(VENV_STAMP) all $(PEERS_STAMP)
	$(VENV)/bin/python -m harness peers --preset $(PEERS) $(PEERS_FLAGS)
	$(VENV)/bin/python -m harness report --newest peers --readme README.md

# The stress suite's long form: every hard case for 50x its short steps, every
# shipped scene for 20,000 steps and a few steps at n = 3e6 (peak memory), into
# results/stress-<UTC time>/; fails if an outcome is not the one its case states.
stress: $(VENV_STAMP) all
	$(VENV)/bin/python -m harness stress --form long

# ASan + UBSan drivers (leak checking on) under the stress suite's short form,
# the hard cases and the bad-input tests: a sanitizer finding exits 86, which no
# expected outcome is.
SANITIZE_TESTS := tests/test_stress.py tests/test_hard_cases.py tests/test_bad_input.py
# The sanitized builds, one compile per core as `all`'s.
sanitize: system $(VENV_STAMP) all
	$(MAKE) -j$(JOBS) bin/sph-asan bin/sph-asan-double
	SPHBENCH_DRIVERS=asan ASAN_OPTIONS=detect_leaks=1:exitcode=86 UBSAN_OPTIONS=print_stacktrace=1:exitcode=86 \
		$(VENV)/bin/python -m pytest -n 2 $(SANITIZE_TESTS)

# --executor slurm against a real single-node SLURM (docs/cluster.md): Debian's
# slurm-wlm and munge installed where missing (as root), then tests/slurm starts
# munged, slurmctld and slurmd itself and stops exactly those, by PID. Where the
# machine cannot run SLURM the tests skip with the reason in one line.
slurm-test: $(VENV_STAMP) all bin/sph-bench
	@tools/ensure-slurm.sh
	SPHBENCH_SLURM=1 $(VENV)/bin/python -m pytest -p no:xdist -s -rs tests/slurm

# Did a commit make the code faster? BASE (a commit, branch, tag or HEAD~1)
# built in a git worktree under build/ab/, against HEAD (default: the working
# tree as it is), the same points interleaved process by process in one study
# results/ab-<UTC time>/, then compared: it fails on a significant slowdown
# (sphbench ab exits 1; make then 2).
# COMPARE_FLAGS adds options (e.g. "--variants gather --repetitions 7").
BASE ?=
HEAD ?=
COMPARE_FLAGS ?=
compare: $(VENV_STAMP) all
	@test -n "$(BASE)" || { echo "make compare: say which commit to compare against, e.g. make compare BASE=HEAD~1" >&2; exit 2; }
	$(VENV)/bin/python -m harness ab --base "$(BASE)" $(if $(HEAD),--head "$(HEAD)") $(COMPARE_FLAGS)

# After every change under variants/: the working tree against BASE (default:
# the commit the pinned ladder was measured at), every O(n) variant on both
# schemes' developed dam breaks (the pinned ladder's states), one thread, 7
# pairs interleaved in one study results/perf-check-<UTC time>/. A benchmark,
# not a test: it prints the table and fails naming each point significantly
# slower beyond 5% (docs/testing.md). PERF_FLAGS adds options.
PERF_FLAGS ?=
perf-check: $(VENV_STAMP) all
	@ladder=$$($(VENV)/bin/python -m harness baseline show ladder --field folder) || exit 2; \
	base="$(BASE)"; \
	if [ -z "$$base" ]; then base=$$($(VENV)/bin/python -m harness baseline show ladder --field commit) || exit 2; fi; \
	echo "perf-check: the working tree against $$base, from $$ladder"; \
	$(VENV)/bin/python -m harness ab --name perf-check --base "$$base" --developed-from "$$ladder" \
		--threads 1 --repetitions 7 --target-seconds 0.15 --wait-quiet 60 $(PERF_FLAGS)

# reports/ from the studies results/baseline.toml pins, else the newest of
# each kind from this machine (the committed reference set on a fresh clone);
# nothing is rerun.
report: $(VENV_STAMP)
	$(VENV)/bin/python -m harness report --readme README.md

# build/ab/ holds the worktrees of `make compare`; git forgets them once they are gone.
clean:
	rm -rf build bin
	-git worktree prune 2>/dev/null
