# Quick start: `make demo`, then `make test`. Either works first on a fresh clone.
# `make check`: the unit tier alone (no process, no DDS), the quick loop while developing.
VENV   := .venv
PY     := $(VENV)/bin/python
PKGS   := d2m2_description kb_common kb_tissue_sim kb_force_control kb_suite kb_bringup kb_analysis kb_experiments kb_ros2cli
STAMP  := $(VENV)/.installed

.PHONY: venv demo check test bench clean

venv: $(STAMP)

$(STAMP): requirements.txt constraints.txt $(foreach p,$(PKGS),src/$(p)/setup.py)
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==23.2.1
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	$(PY) -m pip install --quiet --no-deps $(foreach p,$(PKGS),-e src/$(p))
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/kb_demo

check: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadgroup -m unit

# numpy's AVX-512 kernels off (harmless on a CPU without them): the equality tests (marker simd)
# again on the other SIMD path, so that both are checked on any CI host
NO_AVX512 := AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR X86_V4

test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadgroup --durations=20
	NPY_DISABLE_CPU_FEATURES="$(NO_AVX512)" $(PY) -m pytest -n 2 --dist loadgroup -m simd

bench: $(STAMP)
	$(VENV)/bin/kb_bench
	$(VENV)/bin/kb_bench_batch

clean:
	rm -rf $(VENV) bags/demo_*
