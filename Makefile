# pcnl — the front door.  `make help` lists the targets.
#
# One plain GNU Makefile: a static library (src/ hal/ fsm/), the tools, the test suites and the
# benchmarks, built out of tree into build/<conf>/ with automatic header dependencies.

# The one place the version is written (pcnl.pc of `make install`).
PCNL_VERSION := 0.9.0

CONF ?= release
CONFS := release debug asan
ifeq ($(filter $(CONF),$(CONFS)),)
  $(error CONF=$(CONF) is not a configuration; expected one of: $(CONFS))
endif

BUILD := build/$(CONF)
ifeq ($(origin CXX),default)
  CXX := g++
endif

# Debian packages the project needs; `make deps` installs the missing ones.
DEB_PACKAGES := g++ make pkg-config \
  libeigen3-dev libtomlplusplus-dev libccd-dev libftdi1-dev \
  libgtest-dev libgmock-dev libbenchmark-dev liborocos-kdl-dev \
  libreadline-dev python3-matplotlib \
  zlib1g-dev libnifti2-dev python3-nibabel python3-scipy teem-apps
PKG_CONFIG := pkg-config

# ---------------------------------------------------------------------------- cross build
# CROSS=aarch64-linux-gnu builds for the arm64 control box with Debian's cross toolchain into
# build/aarch64-<conf>/, against the arm64 multiarch -dev packages (headers from /usr/include,
# libraries and .pc files from /usr/lib/aarch64-linux-gnu), and `make CROSS=... test` runs the
# suites under qemu-user (tools/cross/test.sh). Without CROSS nothing here applies.
CROSS ?=
CROSS_TARGETS := aarch64-linux-gnu
DEB_ARCH_aarch64-linux-gnu := arm64
ifneq ($(CROSS),)
  ifeq ($(filter $(CROSS),$(CROSS_TARGETS)),)
    $(error CROSS=$(CROSS) is not a cross target; expected one of: $(CROSS_TARGETS))
  endif
  DEB_ARCH := $(DEB_ARCH_$(CROSS))
  CROSS_QEMU := qemu-$(firstword $(subst -, ,$(CROSS)))
  BUILD := build/$(firstword $(subst -, ,$(CROSS)))-$(CONF)
  ifneq ($(origin CXX),command line)
    CXX := $(CROSS)-g++
  endif
  AR := $(CROSS)-ar
  # Only the target's .pc files (and the architecture-independent ones, eigen3's).
  PKG_CONFIG := PKG_CONFIG_LIBDIR=/usr/lib/$(CROSS)/pkgconfig:/usr/share/pkgconfig pkg-config
  # No fused multiply-add: GCC contracts a*b+c into one FMA (one rounding instead of two) by
  # default (-ffp-contract=fast, also with -std=c++20) wherever the CPU has one, and every
  # arm64 CPU has; the amd64 baseline has none, so the native build never contracts. Off here,
  # the box computes our arithmetic to the same bits as the amd64 build that the suites, the
  # conformance traces and the figures in docs/ were checked with (libm may still differ in a
  # last bit). Whoever builds natively with -mfma or -march=x86-64-v3 must add it there too.
  FP_CONTRACT := -ffp-contract=off
  # libftdi1-dev is not multiarch (the arm64 one would remove the native one): the native
  # package's header (architecture-independent) with the target's runtime library, libftdi1-2,
  # and its libusb; the version from the runtime package (1.5-6 → 10500, as from the .pc file).
  FTDI_PC     := libusb-1.0
  FTDI_CFLAGS := -isystem /usr/include/libftdi1
  FTDI_LIBS   := -l:libftdi1.so.2
  LIBFTDI_VERSION = $(shell dpkg-query -W -f='$${Version}' libftdi1-2:$(DEB_ARCH) 2>/dev/null | sed 's/-.*//' | \
    awk -F. '{ printf "%d", $$1 * 10000 + $$2 * 100 + $$3 }')
  # The toolchain and tools run on the build machine; the libraries are the target's (eigen's
  # headers are architecture-independent: one package serves both). qemu-user is not here:
  # the cross test installs it when it can and skips the run when it cannot.
  DEB_PACKAGES := g++-$(CROSS) make pkg-config libeigen3-dev libftdi1-dev python3-matplotlib \
    $(addsuffix :$(DEB_ARCH),libtomlplusplus-dev libccd-dev libftdi1-2 libusb-1.0-0-dev libgtest-dev \
      libgmock-dev libbenchmark-dev liborocos-kdl-dev libreadline-dev zlib1g-dev libnifti2-dev)
endif

# ---------------------------------------------------------------------------- flags
WARN := -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor \
        -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion
ifeq ($(CI),true)
  WARN += -Werror
endif

OPT_release := -O2 -DNDEBUG -g
OPT_debug   := -O0 -g3
OPT_asan    := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
LDOPT_asan  := -fsanitize=address,undefined

# pkg-config is only run when a recipe needs it, so `make deps` can install it first.
FTDI_PC ?= libftdi1
PKG_CFLAGS = $(patsubst -I%,-isystem %,$(shell $(PKG_CONFIG) --cflags eigen3 tomlplusplus ccd $(FTDI_PC))) $(FTDI_CFLAGS)
PKG_LIBS   = $(shell $(PKG_CONFIG) --libs tomlplusplus ccd $(FTDI_PC)) $(FTDI_LIBS)

# libftdi1's version (its header has no version macro): 1.5 → 10500, for the purge call of
# hal/falcon/libftdi_link.cpp only (ftdi_tcioflush from 1.5, the deprecated purge before).
LIBFTDI_VERSION ?= $(shell $(PKG_CONFIG) --modversion libftdi1 2>/dev/null | awk -F. '{ printf "%d", $$1 * 10000 + $$2 * 100 + $$3 }')
$(BUILD)/obj/hal/falcon/libftdi_link.o: CPPFLAGS += -DPCNL_LIBFTDI_VERSION=$(LIBFTDI_VERSION)

# EIGEN_RUNTIME_NO_MALLOC lets tests forbid Eigen heap allocation around real-time code.
CPPFLAGS := -I. -DEIGEN_RUNTIME_NO_MALLOC -DEIGEN_MPL2_ONLY
CXXFLAGS := -std=c++20 $(WARN) $(OPT_$(CONF)) $(FP_CONTRACT) -MMD -MP -pthread
LDFLAGS  := $(LDOPT_$(CONF)) -pthread

# System headers from test-only libraries are not ours to warn about.
TEST_CPPFLAGS = -isystem /usr/include/kdl
TEST_LIBS     = -lgmock -lgtest_main -lgtest -lorocos-kdl
BENCH_LIBS    = -lbenchmark -lorocos-kdl -lgtest  # test/support uses gtest assertions

# ---------------------------------------------------------------------------- sources
LIB_SRCS   := $(shell find src hal fsm -name '*.cpp' 2>/dev/null | sort)
LIB_OBJS   := $(LIB_SRCS:%.cpp=$(BUILD)/obj/%.o)
LIB        := $(BUILD)/libpcnl.a

# Code shared by the tools (argument parsing, printing): tools/common/*.cpp.
TOOLCOMMON_SRCS := $(wildcard tools/common/*.cpp)
TOOLCOMMON_OBJS := $(TOOLCOMMON_SRCS:%.cpp=$(BUILD)/obj/%.o)

# The image importers (NRRD with zlib, NIfTI with niftilib, STL/OBJ): host-tool code, never in the
# box's library (specs/imaging-anatomy.md: the box loads only SDF files). Linked by the tools
# that list them in TOOL_OBJS_<name> and by the imaging suite.
IMAGING_SRCS := $(wildcard tools/imaging/*.cpp)
IMAGING_OBJS := $(IMAGING_SRCS:%.cpp=$(BUILD)/obj/%.o)
IMAGING_LIBS := -lnifti2 -lznz -lz
$(IMAGING_OBJS): CPPFLAGS += -isystem /usr/include/nifti

# Every directory tools/<name>/ with a main.cpp is a program build/<conf>/bin/<name>.
TOOL_NAMES := $(patsubst tools/%/main.cpp,%,$(wildcard tools/*/main.cpp))
TOOL_BINS  := $(TOOL_NAMES:%=$(BUILD)/bin/%)

# Every directory test/<suite>/ (not support, data, bench) is one GoogleTest binary.
TEST_SUITES := $(filter-out support data bench fuzz,$(notdir $(patsubst %/,%,$(wildcard test/*/))))
TEST_BINS   := $(TEST_SUITES:%=$(BUILD)/test/%)
TESTSUP_SRCS := $(wildcard test/support/*.cpp)
TESTSUP_OBJS := $(TESTSUP_SRCS:%.cpp=$(BUILD)/obj/%.o)

BENCH_SRCS := $(wildcard test/bench/*.cpp)
BENCH_OBJS := $(BENCH_SRCS:%.cpp=$(BUILD)/obj/%.o)
BENCH_BIN  := $(BUILD)/bench/pcnl-bench

# Objects reached through the pattern rules are kept (never deleted as intermediates); a missing
# one is rebuilt even when the archive or binary that holds it is newer (no empty .SECONDARY:,
# which would treat every target as intermediate and skip it).
.PRECIOUS: $(BUILD)/obj/%.o $(BUILD)/obj/test/%.o $(BUILD)/obj/fuzz-replay/%.o

.DEFAULT_GOAL := all
.PHONY: all build tools tests bench test run deps help clean fuzz fuzz-build

all: build

build: $(LIB) $(TOOL_BINS) $(TEST_BINS) $(BENCH_BIN)

tools: $(TOOL_BINS)
tests: $(TEST_BINS)

# ---------------------------------------------------------------------------- rules
$(BUILD)/obj/%.o: %.cpp
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(PKG_CFLAGS) $(CXXFLAGS) -c $< -o $@

$(BUILD)/obj/test/%.o: test/%.cpp
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(TEST_CPPFLAGS) $(PKG_CFLAGS) $(CXXFLAGS) -c $< -o $@

$(LIB): $(LIB_OBJS)
	@mkdir -p $(@D)
	rm -f $@ && $(AR) rcs $@ $^

# objs_of DIR: the objects of the .cpp files directly in DIR.
objs_of = $(patsubst %.cpp,$(BUILD)/obj/%.o,$(wildcard $(1)/*.cpp))

.SECONDEXPANSION:
# Libraries only one tool needs: TOOL_LIBS_<name>.
TOOL_LIBS_pcnl-step := -lreadline
TOOL_OBJS_pcnl-phantom := $(IMAGING_OBJS)
TOOL_LIBS_pcnl-phantom := $(IMAGING_LIBS)
TOOL_OBJS_pcnl-anatomy := $(IMAGING_OBJS)
TOOL_LIBS_pcnl-anatomy := $(IMAGING_LIBS)

$(BUILD)/bin/%: $$(call objs_of,tools/$$*) $$(TOOL_OBJS_$$*) $(TOOLCOMMON_OBJS) $(LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ $(PKG_LIBS) $(TOOL_LIBS_$*) -o $@

# Objects from outside test/ one suite links (the tools are not a library): TEST_OBJS_<suite>.
TEST_OBJS_unit := $(addprefix $(BUILD)/obj/tools/pcnl-assess/,teleop_sim.o study.o)
TEST_OBJS_imaging := $(IMAGING_OBJS) $(addprefix $(BUILD)/obj/tools/pcnl-phantom/,anatomy.o phantom.o)
TEST_LIBS_imaging := $(IMAGING_LIBS)
TEST_OBJS_cli  := $(addprefix $(BUILD)/obj/tools/pcnl-step/,console.o connection.o json.o status.o) \
                  $(BUILD)/obj/tools/common/cli.o
# The fuzz targets, each with its entry point renamed pcnl_fuzz_<target>, for the replay suite.
FUZZ_TARGETS := $(patsubst test/fuzz/%.cpp,%,$(wildcard test/fuzz/*.cpp))
TEST_OBJS_fuzz-replay := $(FUZZ_TARGETS:%=$(BUILD)/obj/fuzz-replay/%.o)

$(BUILD)/obj/fuzz-replay/%.o: test/fuzz/%.cpp
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(PKG_CFLAGS) $(CXXFLAGS) -DLLVMFuzzerTestOneInput=pcnl_fuzz_$* -c $< -o $@

$(BUILD)/test/%: $$(call objs_of,test/$$*) $$(TEST_OBJS_$$*) $(TESTSUP_OBJS) $(LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ $(PKG_LIBS) $(TEST_LIBS) $(TEST_LIBS_$*) -o $@

$(BENCH_BIN): $(BENCH_OBJS) $(IMAGING_OBJS) $(TESTSUP_OBJS) $(LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ $(PKG_LIBS) $(BENCH_LIBS) $(IMAGING_LIBS) -o $@

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)

# ---------------------------------------------------------------------------- front door
# `make test` and `make run` read the repository's config/ even on a box with /etc/pcnl: the
# tools' search order (tools/common/cli.hpp) takes $PCNL_CONFIG_DIR first.
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

deps:
	@sh tools/deps.sh $(DEB_PACKAGES)

# With CROSS the suites run under qemu-user (tools/cross/test.sh), installed here when missing
# and installable; without it they are built and their run is skipped with a message.
# SUITES="unit fsm" (CROSS only) builds and runs those suites alone: emulation is slow.
ifeq ($(CROSS),)
test:
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory -j$(JOBS) tests tools $(BENCH_BIN)
	@PCNL_CONFIG_DIR=$(CURDIR)/config PCNL_BIN_DIR=$(BUILD)/bin PCNL_CONF=$(CONF) sh test/run-suites.sh $(BUILD) $(TEST_BINS)
else
SUITES ?= $(TEST_SUITES)
ifneq ($(filter-out $(TEST_SUITES),$(SUITES)),)
  $(error SUITES=$(SUITES): $(filter-out $(TEST_SUITES),$(SUITES)) is not a suite; expected some of: $(TEST_SUITES))
endif
CROSS_TEST_BINS := $(SUITES:%=$(BUILD)/test/%)
# The tools for the suites that start them by path; the benchmarks are built with every suite.
CROSS_BUILT := $(CROSS_TEST_BINS) $(if $(filter-out unit fsm,$(SUITES)),tools) \
  $(if $(filter-out $(SUITES),$(TEST_SUITES)),,$(BENCH_BIN))
test:
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory -j$(JOBS) $(CROSS_BUILT)
	@command -v $(CROSS_QEMU) >/dev/null 2>&1 || sh tools/deps.sh qemu-user || \
	  echo "test: qemu-user could not be installed; the $(CROSS) suites will not run"
	@PCNL_CONFIG_DIR=$(CURDIR)/config sh tools/cross/test.sh $(CROSS) $(BUILD) $(CONF) $(CROSS_TEST_BINS)
endif

run:
ifneq ($(CROSS),)
	@echo "run: the CROSS=$(CROSS) programs run on the box; make run is the native simulated run" >&2; exit 2
endif
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory -j$(JOBS) tools
	@PCNL_CONFIG_DIR=$(CURDIR)/config sh tools/pcnld/run-sim.sh $(BUILD)/bin

bench:
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory -j$(JOBS) $(BENCH_BIN)
	@mkdir -p build/bench
	@$(MAKE) --no-print-directory -j$(JOBS) $(BUILD)/bin/meca500-sim
	PCNL_BIN_DIR=$(BUILD)/bin $(BENCH_BIN) --config config/meca500.toml --benchmark_out=build/bench/bench.json --benchmark_out_format=json

# Every parser under libFuzzer (needs clang, installed on demand): one target per
# test/fuzz/<target>.cpp, each linked against src/ built once with the sanitizers
# (build/fuzz/obj/, fuzzer-no-link), each run from its seeds (test/fuzz/regressions/<target>/ and
# the seed files below) until FUZZ_RUNS executions (default 10^6, the issue-17 bar) or FUZZ_TIME
# seconds (0: no limit), whichever comes first. `make fuzz FUZZ_TARGET=scenario` runs one.
FUZZ_RUNS ?= 1000000
FUZZ_TIME ?= 0
FUZZ_TARGET ?= $(FUZZ_TARGETS)
FUZZ_DIR  := build/fuzz
FUZZ_SAN  := -fsanitize=address,undefined
# Eigen's functions are not coverage-traced (they are still sanitized): test/fuzz/coverage-ignore.txt.
FUZZ_COV_IGNORE := test/fuzz/coverage-ignore.txt
FUZZ_COV  := -fsanitize-coverage-ignorelist=$(FUZZ_COV_IGNORE)
FUZZ_CXXFLAGS = -std=c++20 -g -O1 -MMD -MP -I. -DEIGEN_MPL2_ONLY $(PKG_CFLAGS)
FUZZ_SRCS := $(shell find src -name '*.cpp' 2>/dev/null | sort)
FUZZ_OBJS := $(FUZZ_SRCS:%.cpp=$(FUZZ_DIR)/obj/%.o)
FUZZ_LIB  := $(FUZZ_DIR)/libpcnl-fuzz.a
FUZZ_BINS := $(FUZZ_TARGETS:%=$(FUZZ_DIR)/bin/%)
# New crash-*, leak-*, timeout-* and oom-* inputs land in test/fuzz/regressions/<target>/, where
# `make test` replays them (test/fuzz-replay); commit the ones worth keeping.
FUZZ_REGRESSIONS := test/fuzz/regressions
# Seeds beside the committed regressions: the shipped config files for the TOML readers, a
# demonstration, a field file and protocol traffic (a corpus dir per target, kept between runs).
FUZZ_SEEDS_robot_config    := config/meca500.toml
FUZZ_SEEDS_safety_config   := config/safety.toml
FUZZ_SEEDS_field_config    := config/field.toml
FUZZ_SEEDS_bend_config     := config/bending.toml
FUZZ_SEEDS_box_config      := config/box.toml config/sim.toml
FUZZ_SEEDS_scenario        := config/scenarios/phantom.toml config/scenarios/patient.toml

$(FUZZ_DIR)/obj/%.o: %.cpp $(FUZZ_COV_IGNORE)
	@mkdir -p $(@D)
	clang++ $(FUZZ_CXXFLAGS) $(FUZZ_SAN) $(FUZZ_COV) -fsanitize=fuzzer-no-link -c $< -o $@

# Header dependencies of the sanitized objects and targets (-MMD above), as for the main build.
-include $(shell find $(FUZZ_DIR) -name '*.d' 2>/dev/null)

$(FUZZ_LIB): $(FUZZ_OBJS)
	rm -f $@ && ar rcs $@ $^

$(FUZZ_DIR)/bin/%: test/fuzz/%.cpp $(wildcard test/fuzz/*.hpp) $(FUZZ_COV_IGNORE) $(FUZZ_LIB)
	@mkdir -p $(@D)
	clang++ $(FUZZ_CXXFLAGS) $(FUZZ_SAN) $(FUZZ_COV) -fsanitize=fuzzer $< $(FUZZ_LIB) $(PKG_LIBS) -o $@

fuzz-build:
	@sh tools/deps.sh clang $(DEB_PACKAGES)
	@$(MAKE) --no-print-directory -j$(JOBS) $(FUZZ_BINS) $(BUILD)/bin/pcnl-field

fuzz: fuzz-build
	@mkdir -p $(FUZZ_TARGETS:%=$(FUZZ_DIR)/corpus/%) $(FUZZ_TARGETS:%=$(FUZZ_REGRESSIONS)/%)
	@awk 'BEGIN { print "t_s,x_m,y_m,z_m"; for (i = 0; i <= 100; i++) printf "%g,%g,0,%g\n", i, 0.2, 0.1 - i * 0.0005 }' > $(FUZZ_DIR)/corpus/demonstration_csv/seed.csv
	@$(BUILD)/bin/pcnl-field build --demos $(FUZZ_DIR)/corpus/demonstration_csv/seed.csv --out $(FUZZ_DIR)/corpus/field_loader/seed.field --resolution 6 >/dev/null 2>&1
	@printf '[3000][Connected to Meca500 R3 v9.1.0]\0[2007][1,1,0,0,0,1,1]\0[2200][5016662,0.000000,1.5,-2,0,0,0]\0[2230][5016662]\0MoveJoints(10, -20, 1e-05, 0, 15, 0)\0' > $(FUZZ_DIR)/corpus/meca500_parser/seed
	@printf '<MPAAMPAAMPAADA><AAAAAAAAAAAAAA>' > $(FUZZ_DIR)/corpus/falcon_packets/seed
	@$(foreach t,$(FUZZ_TARGETS),$(if $(FUZZ_SEEDS_$(t)),cp $(FUZZ_SEEDS_$(t)) $(FUZZ_DIR)/corpus/$(t)/ &&)) true
	@for t in $(FUZZ_TARGET); do \
	  echo "fuzz: $$t (FUZZ_RUNS=$(FUZZ_RUNS), FUZZ_TIME=$(FUZZ_TIME) s; log $(FUZZ_DIR)/$$t.log)"; \
	  $(FUZZ_DIR)/bin/$$t -runs=$(FUZZ_RUNS) -max_total_time=$(FUZZ_TIME) -artifact_prefix=$(FUZZ_REGRESSIONS)/$$t/ \
	    -print_final_stats=1 $(FUZZ_DIR)/corpus/$$t $(FUZZ_REGRESSIONS)/$$t > $(FUZZ_DIR)/$$t.log 2>&1 \
	    || { tail -n 40 $(FUZZ_DIR)/$$t.log; echo "fuzz: $$t FAILED: the input is under $(FUZZ_REGRESSIONS)/$$t/"; exit 1; }; \
	  grep -E '^stat::(number_of_executed_units|peak_rss_mb)' $(FUZZ_DIR)/$$t.log; \
	done

# `make install` and `make uninstall` (PREFIX, DESTDIR, ...): tools/install/install.mk.
include tools/install/install.mk

help:
	@echo "pcnl — controller library and control-box firmware for robot-assisted PCNL"
	@echo
	@echo "  make            build everything (library, tools, tests, benchmarks) into build/\$$CONF/"
	@echo "  make run        install missing packages, build, run the whole simulated procedure (out/run/)"
	@echo "  make test       install missing packages, build, run every test suite"
	@echo "  make bench      build and run the benchmarks (JSON under build/bench/)"
	@echo "  make fuzz       fuzz every parser (test/fuzz/*.cpp) to FUZZ_RUNS=10^6 executions each (FUZZ_TIME caps s, FUZZ_TARGET picks; installs clang)"
	@echo "  make deps       install the missing Debian packages ($(DEB_PACKAGES))"
	@echo "  make install    build \$$CONF and install under PREFIX=/usr/local (DESTDIR, BINDIR, LIBDIR, INCLUDEDIR,"
	@echo "                  SYSCONFDIR, UNITDIR, UDEVDIR, SYSUSERSDIR: see tools/install/install.mk)"
	@echo "  make uninstall  remove what make install put there (same variables); edited configs are kept"
	@echo "  make clean      remove build/"
	@echo
	@echo "  CONF=release|debug|asan   build configuration (default release); e.g. make CONF=asan test"
	@echo "  CI=true                   warnings are errors"
	@echo "  CROSS=aarch64-linux-gnu   build for the arm64 box into build/aarch64-\$$CONF/ (Debian cross toolchain, arm64"
	@echo "                            multiarch -dev packages); with test, run the suites under qemu-user"
	@echo "                            (SUITES=\"unit fsm\" builds and runs those alone; each suite stops after"
	@echo "                            PCNL_CROSS_SUITE_TIMEOUT s, default 7200)"

clean:
	rm -rf build
