# rgbdhand: the two commands a new user needs (see README.md).
#   make demo   install what is missing, build, run the main job on the bundled default input
#   make test   install what is missing, build, run the whole test suite (ctest)
# Also: make build, make bench, make format, make clean.

BUILD   ?= build
MAKEFLAGS += --no-print-directory
JOBS    ?= $(shell nproc)
WERROR  ?= ON
DEMO    ?= $(BUILD)/demo

# Debian 12 packages the build and the tests need (see ../shared/DEPENDENCIES.md for the traps).
APT_PACKAGES := cmake g++ make pkg-config libopencv-dev libopencv-contrib-dev opencv-data \
  libeigen3-dev libtbb-dev libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev \
  libyaml-cpp-dev \
  libfreenect-dev libopenni2-dev librosbag-storage-dev libsensor-msgs-dev

RGBDHAND := $(BUILD)/bin/rgbdhand

.PHONY: all deps configure build test demo bench format clean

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

bench: build
	$(BUILD)/bin/rgbdhand_bench

format:
	find include src apps tests bench -name '*.h' -o -name '*.cpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD)
