# FRAME — build, test and run. `make run`, `make test` (see README.md).
# Every target installs what is missing first (tools/install-deps.sh: apt-get
# as root, npm for the web and lint packages), non-interactively.

CC      ?= gcc
BUILD   ?= build
OPT     ?= -O2
SAN     ?=
# the sub-makes that compile the suite use every core (the top level stays serial: deps installs first)
NPROC   := $(shell nproc 2>/dev/null || echo 1)
PKGS    := libmicrohttpd jansson sqlite3 libpq libcurl gsl fftw3 cmocka netcdf sndfile
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
# -Wno-missing-field-initializers: a struct grows by appending fields (engine_condition.inputs,
# effects_effect.inputs, effects_context.inputs); C zeroes the fields an initialiser leaves out, which is
# the documented "not given" of each, so positional initialisers written before stay right.
CFLAGS   = -std=c11 -D_GNU_SOURCE -Wall -Wextra -Wno-missing-field-initializers -Werror $(OPT) -g -pthread -MMD -MP $(SAN) \
           -I. $(PKG_CFLAGS)
LDLIBS  := $(shell pkg-config --libs $(PKGS) 2>/dev/null) -lqhull_r -lm -pthread -ldl
LDFLAGS := $(SAN)

ENGINE_SRC := $(wildcard engine/*.c engine/*/*.c)
DB_SRC     := $(wildcard db/*.c)
API_SRC    := $(wildcard api/*.c api/*/*.c)
SERVER_SRC := $(filter-out server/main.c,$(wildcard server/*.c))
CLI_SRC    := $(wildcard cli/*.c)
TEST_SRC   := $(wildcard tests/*/test_*.c)
TEST_LIB   := $(wildcard tests/support/*.c)

obj = $(patsubst %.c,$(BUILD)/obj/%.o,$(1))
LIBENGINE := $(BUILD)/libengine.a
LIBDB     := $(BUILD)/libdb.a
LIBAPI    := $(BUILD)/libapi.a
LIBSERVER := $(BUILD)/libserver.a
LIBS      := $(LIBSERVER) $(LIBAPI) $(LIBDB) $(LIBENGINE)
TESTS     := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRC))

.PHONY: install effect all deps run test test-asan debug bench fuzz check check-layers check-objects check-cppcheck check-format format lint clean backup programs tests
.DEFAULT_GOAL := all

# The public targets install what is missing first, then build in a fresh
# make, so that pkg-config sees the packages just installed.
all: deps
	@$(MAKE) --no-print-directory programs
programs: $(BUILD)/frame-server $(BUILD)/frame
tests: programs $(TESTS) $(TEST_PLUGINS)

deps:
	@sh tools/install-deps.sh

# The numerical core is built for speed: -O3 (vectorisation) and no errno
# from libm, so loops over sqrt/exp vectorise; ISA-specific kernels use
# runtime dispatch (target_clones / __builtin_cpu_supports), never -march.
ENGINE_OPT ?= -O3 -fno-math-errno
ifeq ($(filter -O0 -O1,$(OPT)),)
$(BUILD)/obj/engine/%.o: OPT = $(ENGINE_OPT)
endif

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(LIBENGINE): $(call obj,$(ENGINE_SRC))
$(LIBDB): $(call obj,$(DB_SRC))
$(LIBAPI): $(call obj,$(API_SRC))
$(LIBSERVER): $(call obj,$(SERVER_SRC))
$(BUILD)/lib%.a:
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(BUILD)/frame-server: $(call obj,server/main.c) $(LIBS)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/frame: $(call obj,$(CLI_SRC) server/pool.c) $(LIBAPI) $(LIBDB) $(LIBENGINE)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

# Each test links only the modules below it, so the layering is enforced by the linker.
$(BUILD)/tests/engine/%: $(BUILD)/obj/tests/engine/%.o $(LIBENGINE)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)
# The allocation-failure tests (tests/support/alloc_inject.h) see every
# allocation of the statically linked code through the linker's --wrap.
ALLOC_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=strdup,--wrap=free
$(BUILD)/tests/engine/test_alloc $(BUILD)/tests/engine/test_measure $(BUILD)/tests/api/test_alloc: LDFLAGS += $(ALLOC_WRAP)
$(BUILD)/tests/db/%: $(BUILD)/obj/tests/db/%.o $(LIBDB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)
$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(call obj,$(TEST_LIB)) $(LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

# Effect plug-ins (engine/effect_plugin.h): shared objects loaded by
# --effects-dir. The test suite's own (tests/plugins/*.c) go to
# BUILD/plugins; the tests that load them wait for them (order-only: not linked).
PLUGIN_CFLAGS = -std=c11 -D_GNU_SOURCE -Wall -Wextra -Werror -O2 -fPIC -shared -I.
TEST_PLUGINS := $(patsubst tests/plugins/%.c,$(BUILD)/plugins/%.so,$(wildcard tests/plugins/*.c))
$(BUILD)/plugins/%.so: tests/plugins/%.c engine/effect_plugin.h engine/effects.h
	@mkdir -p $(dir $@)
	$(CC) $(PLUGIN_CFLAGS) -o $@ $< -lm
$(BUILD)/plugins/%.so: examples/effects/%.c engine/effect_plugin.h engine/effects.h
	@mkdir -p $(dir $@)
	$(CC) $(PLUGIN_CFLAGS) -o $@ $< -lm
$(BUILD)/tests/server/test_plugins $(BUILD)/tests/api/test_plugins: | $(TEST_PLUGINS)
# make effect SRC=my_effect.c [OUT=my_effect.so]: one plug-in against this tree.
effect:
	@test -n "$(SRC)" || { echo "usage: make effect SRC=my_effect.c [OUT=my_effect.so]"; exit 2; }
	$(CC) $(PLUGIN_CFLAGS) -o $(or $(OUT),$(basename $(SRC)).so) $(SRC) -lm

# make install [PREFIX=/usr/local] [DESTDIR=]: the programs, the plug-in
# headers (include/frame/engine/) and pkg-config's frame-effect.pc.
PREFIX ?= /usr/local
install: programs
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/include/frame/engine $(DESTDIR)$(PREFIX)/lib/pkgconfig
	install -m 755 $(BUILD)/frame-server $(BUILD)/frame $(DESTDIR)$(PREFIX)/bin/
	install -m 644 engine/effect_plugin.h engine/effects.h $(DESTDIR)$(PREFIX)/include/frame/engine/
	sed -e 's|@PREFIX@|$(PREFIX)|' tools/frame-effect.pc.in >$(DESTDIR)$(PREFIX)/lib/pkgconfig/frame-effect.pc

# make test-engine, test-db, test-api, ...: one module's tests only.
test-%: deps
	@$(MAKE) --no-print-directory $(filter $(BUILD)/tests/$*/%,$(TESTS))
	@sh tests/run.sh $(BUILD) "tests/$*/"

# make test [T=name]: every test binary (or those whose name contains T),
# then one summary line "N passed, N failed"; non-zero exit on any failure.
test: deps
	@$(MAKE) --no-print-directory -j$(NPROC) tests
	@$(MAKE) --no-print-directory check
	@FRAME_BUILD=$(BUILD) sh tests/run.sh $(BUILD) "$(T)"

# The same suite under AddressSanitizer and UndefinedBehaviorSanitizer.
debug:
	@sh tools/install-deps.sh
	@$(MAKE) --no-print-directory -j$(NPROC) BUILD=build/debug OPT=-O1 SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" programs $(patsubst $(BUILD)/%,build/debug/%,$(TESTS))
# The long identification-accuracy run is left out under the sanitizers (its
# code paths run at small scale in tests/server/test_jobs); SKIP= to include it.
SKIP ?= test_identify_accuracy test_hart2_identify
test-asan: debug
	@ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 FRAME_SKIP="$(SKIP)" FRAME_BUILD=build/debug sh tests/run.sh build/debug "$(T)"

# make fuzz: a long run of the request fuzzer (tests/fuzz/test_fuzz.c; the
# suite runs 3000 iterations of it), FUZZ_ITERATIONS requests from FUZZ_SEED,
# under ASan and UBSan (SAN= for the plain build's speed).
FUZZ_ITERATIONS ?= 200000
FUZZ_SEED ?= 19
FUZZ_BUILD ?= build/debug
fuzz: deps
	@$(MAKE) --no-print-directory BUILD=$(FUZZ_BUILD) OPT=-O1 SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" $(FUZZ_BUILD)/tests/fuzz/test_fuzz
	@ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 FUZZ_SECONDS=0 FUZZ_ITERATIONS=$(FUZZ_ITERATIONS) FUZZ_SEED=$(FUZZ_SEED) CMOCKA_MESSAGE_OUTPUT=STDOUT $(FUZZ_BUILD)/tests/fuzz/test_fuzz

run: all
	@mkdir -p var
	./$(BUILD)/frame-server $(ARGS)

bench: all
	@$(MAKE) --no-print-directory $(BUILD)/tests/bench/bench_engine $(BUILD)/tests/bench/bench_predict \
		$(BUILD)/tests/bench/bench_hooks
	@sh tests/bench/run.sh $(BUILD)
	@$(BUILD)/tests/bench/bench_hooks
	@echo "== the seed's estimation claim (section 5.2) at 5x5 deg, 512 samples"
	@$(BUILD)/tests/bench/bench_predict
	@echo "== /footprint (issue 17) on 2 cores"
	@$(MAKE) --no-print-directory $(BUILD)/tests/bench/bench_footprint && $(BUILD)/tests/bench/bench_footprint
	@$(MAKE) --no-print-directory $(BUILD)/tests/api/test_identify_accuracy
	@echo "== baseline identification (issue 4), $$(nproc) cores: $$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
	@sh tests/bench/bench_identify.sh $(BUILD)
	@echo "== identification of a flight-test-sized dataset (issue 14): 3 conditions x 41 observers x 1024 samples"
	@$(MAKE) --no-print-directory $(BUILD)/tests/bench/bench_identify_large && $(BUILD)/tests/bench/bench_identify_large
	@echo "== campaign across PostgreSQL replicas (issue 18)"
	@sh tests/bench/bench_campaign_pg.sh $(BUILD)
	@echo "== engine fidelity switches on the OLS and HART II baselines (issue 16)"
	@$(MAKE) --no-print-directory $(BUILD)/tests/bench/study_fidelity $(BUILD)/tests/bench/study_fidelity_keep_low \
		$(BUILD)/tests/bench/study_fidelity_no_inplane && $(BUILD)/tests/bench/study_fidelity

$(BUILD)/tests/bench/%: $(BUILD)/obj/tests/bench/%.o $(call obj,$(TEST_LIB)) $(LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)
# issue 16 study (tests/bench/study_fidelity.c): the build-time switches of engine/effects/bvi_effect.c in a
# variant object linked ahead of libengine.a (whose own bvi_effect.o is then not pulled in).
STUDY_BVI_keep_low := -DBVI_KEEP_LOW=1
STUDY_BVI_no_inplane := -DBVI_INPLANE=0
$(BUILD)/obj/study/bvi_effect_%.o: engine/effects/bvi_effect.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(ENGINE_OPT) $(STUDY_BVI_$*) -c $< -o $@
$(BUILD)/tests/bench/study_fidelity_%: $(BUILD)/obj/tests/bench/study_fidelity.o $(BUILD)/obj/study/bvi_effect_%.o \
		$(call obj,$(TEST_LIB)) $(LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)
$(BUILD)/tests/bench/study_generalisation_%: $(BUILD)/obj/tests/bench/study_generalisation.o \
		$(BUILD)/obj/study/bvi_effect_%.o $(call obj,$(TEST_LIB)) $(LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

backup: all
	./$(BUILD)/frame backup $(or $(DB),var/frame.db) $(or $(TO),var/frame-backup.db)

# The layering, checked twice: the includes as they are written, and the
# symbols the compiled objects really use (tools/layers.sh: forbidden module
# references and cycles between files).
LAYER_SRC = $(1) -name '*.[ch]'
check-layers:
	@! grep -nE '#include *[<"](sqlite3|microhttpd|jansson|curl/|netcdf|sndfile|(db|api|server|cli)/)' $$(find engine $(call LAYER_SRC)) || { echo "engine/ must stay pure numerics (libc, libm, GSL, FFTW, qhull)"; exit 1; }
	@! grep -nE '#include *[<"](microhttpd|jansson|curl/|(engine|api|server|cli)/)' $$(find db $(call LAYER_SRC)) || { echo "db/ owns SQL and nothing else"; exit 1; }
	@! grep -nE '#include *[<"](microhttpd|(server|cli)/)' $$(find api $(call LAYER_SRC)) || { echo "api/ must not know HTTP or the server"; exit 1; }
	@! grep -nE '#include *"(engine|db)/' $$(find server $(call LAYER_SRC)) || { echo "server/ reaches the engine and the store through api/"; exit 1; }
	@echo "layers ok (includes)"
check-objects: programs
	@sh tools/layers.sh $(BUILD)

# make check: the layering, cppcheck and the formatter, all part of make test.
check: check-layers check-objects check-cppcheck check-format
check-cppcheck:
	@cppcheck --quiet --error-exitcode=1 --std=c11 --enable=warning,portability --inline-suppr \
	  --suppress=missingIncludeSystem --library=tools/cppcheck/jansson.cfg $(CPPCHECK_FLAGS) -I. engine db api server cli && echo "cppcheck ok"

# One formatter (clang-format, .clang-format) over every C file of the tree.
FORMAT_SRC = $(shell find engine db api server cli tests -name '*.[ch]' -not -path '*/node_modules/*')
format:
	@clang-format -i $(FORMAT_SRC)
check-format:
	@clang-format --dry-run --Werror $(FORMAT_SRC) && echo "format ok"

clean:
	rm -rf build

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
