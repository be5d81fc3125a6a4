# rgbdhand: the two commands a new user needs (see README.md).
#   make demo   install what is missing, build, run the main job on the bundled default input
#   make test   install what is missing, build, run the whole test suite (ctest)
#   make sanitize  the whole test suite again, built with AddressSanitizer + UndefinedBehaviorSanitizer
#   make soak      the main job over 10000 generated frames; fails when resident memory grows
#   make fuzz      every libFuzzer target for FUZZ_SECONDS each (clang; fuzz/README.md)
# Also: make build, make bench, make format, make clean. .ci/run runs make test and make sanitize.

BUILD   ?= build
MAKEFLAGS += --no-print-directory
JOBS    ?= $(shell nproc)
WERROR  ?= ON
DEMO    ?= $(BUILD)/demo

# Debian 12 packages the build and the tests need (see ../shared/DEPENDENCIES.md for the traps).
APT_PACKAGES := cmake g++ make pkg-config libopencv-dev libopencv-contrib-dev opencv-data \
  libeigen3-dev libtbb-dev libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev \
  libyaml-cpp-dev \
  libfreenect-dev libopenni2-dev librosbag-storage-dev libsensor-msgs-dev libopen3d-dev

# Reliability builds (issue 10): their own build folders, so they never disturb the normal one.
SANITIZE_BUILD ?= build-asan
FUZZ_BUILD     ?= build-fuzz
FUZZ_SECONDS   ?= 60
SOAK_FRAMES    ?= 10000
FUZZ_APT_PACKAGES := clang libclang-rt-14-dev
# Sanitizer runtime options: abort on the first report so ctest sees it; leaks checked at exit.
SANITIZER_ENV := ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizer/lsan.supp:print_suppressions=0

RGBDHAND := $(BUILD)/bin/rgbdhand

.PHONY: all deps configure build test demo bench format clean sanitize soak fuzz fuzz-deps

all: build

deps:
	@missing=""; \
	for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "Installing missing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" -eq 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

configure: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DRGBDHAND_BUILD_TESTS=ON -DRGBDHAND_BUILD_BENCHMARKS=ON -DRGBDHAND_WERROR=$(WERROR) \
	  -DPython3_EXECUTABLE=/usr/bin/python3

build: configure
	cmake --build $(BUILD) -j$(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

demo: build
	@mkdir -p $(DEMO)
	$(RGBDHAND) synth --out $(DEMO)/scene --frames 60 --seed 1 --hands 2 --motion path --color-size 960x540 --overwrite
	$(RGBDHAND) run $(DEMO)/scene --out $(DEMO)/run --overlays --video $(DEMO)/run/overlay.avi --overwrite
	$(RGBDHAND) info $(DEMO)/scene
	$(RGBDHAND) view $(DEMO)/scene --frame 10 --out $(DEMO)/frame10.png
	$(RGBDHAND) cloud $(DEMO)/scene --frame 0 --out $(DEMO)/frame0.ply
	$(RGBDHAND) register $(DEMO)/scene --out $(DEMO)/registered --overwrite
	$(RGBDHAND) fill-holes $(DEMO)/scene --out $(DEMO)/filled --overwrite
	$(RGBDHAND) segment $(DEMO)/scene --out $(DEMO)/hands
	$(RGBDHAND) eval segment $(DEMO)/scene --method sphere
	@echo
	@echo "Demo results in $(DEMO)/:"
	@echo "  run/         the main job (rgbdhand run): frames.jsonl (one JSON line per frame: people, tracked hands,"
	@echo "               fingertips, gestures, pointing rays, events, timings), overlays/*.png, overlay.avi,"
	@echo "               summary.json, report.txt, config.yml (schema and options: docs/run.md)"
	@echo "  scene/       synthetic RGB-D recording with ground truth (TUM layout + calibration.yml + groundtruth.jsonl)"
	@echo "  frame10.png  frame 10 as a picture: colour, depth in metres, colour registered to depth"
	@echo "  frame0.ply   frame 0 as a coloured point cloud in metres"
	@echo "  registered/  colour registered to the depth camera"
	@echo "  filled/      depth with holes filled"
	@echo "  hands/       hand masks, overlays, hands.jsonl (palm centres, contours) and contact_sheet.png"

# The test suite built with -fsanitize=address,undefined (-O1, line tables), without benchmarks.
# Without the optional Open3D component (reconstruct): libOpen3D is not instrumented, and this build
# also checks that the CLI compiles without it (docs/reconstruct.md).
sanitize: deps
	cmake -S . -B $(SANITIZE_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
	  -DRGBDHAND_SANITIZE=address,undefined -DRGBDHAND_BUILD_TESTS=ON -DRGBDHAND_BUILD_BENCHMARKS=OFF \
	  -DRGBDHAND_WERROR=$(WERROR) -DPython3_EXECUTABLE=/usr/bin/python3 -DRGBDHAND_WITH_OPEN3D=OFF
	cmake --build $(SANITIZE_BUILD) -j$(JOBS)
	$(SANITIZER_ENV) ctest --test-dir $(SANITIZE_BUILD) --output-on-failure -j$(JOBS) --timeout 900 -E OpenNI2
	@# OpenNI2 dlcloses its device drivers at shutdown, so what they never free shows up as leaks from an
	@# unknown module that no suppression can name: these tests run with every check but the leak one.
	$(SANITIZER_ENV) ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
	  ctest --test-dir $(SANITIZE_BUILD) --output-on-failure -j$(JOBS) --timeout 900 -R OpenNI2

# The main job over a long generated sequence (two people, two hands each), memory sampled every 500
# frames; exit status 4 when it grows by more than 16 MiB after the first 1000 frames.
soak: build
	$(RGBDHAND) run --synth-frames $(SOAK_FRAMES) --synth-people 2 --synth-hands 2 --memory \
	  --max-memory-growth 16 --out $(BUILD)/soak --overwrite
	@echo "soak: report in $(BUILD)/soak/report.txt, samples in $(BUILD)/soak/summary.json (resident_mib)"

fuzz-deps:
	@$(MAKE) deps APT_PACKAGES="$(FUZZ_APT_PACKAGES)"

# libFuzzer targets (fuzz/): clang with -fsanitize=fuzzer,address,undefined; FUZZ_SECONDS per target.
fuzz: deps fuzz-deps
	cmake -S . -B $(FUZZ_BUILD) -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DRGBDHAND_BUILD_FUZZERS=ON -DRGBDHAND_BUILD_TESTS=OFF -DRGBDHAND_BUILD_BENCHMARKS=OFF \
	  -DRGBDHAND_BUILD_APPS=OFF -DPython3_EXECUTABLE=/usr/bin/python3
	cmake --build $(FUZZ_BUILD) -j$(JOBS)
	fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

bench: build
	$(BUILD)/bin/rgbdhand_bench

format:
	find include src apps tests bench -name '*.h' -o -name '*.cpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD)
