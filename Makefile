# The two commands a new user types:  `make demo`  and  `make test`.
# Both install what is missing first: `make demo` the npm packages only (node_modules; the page needs
# no Python), `make test` those and a Python venv in .venv with everything (pip install -e '.[train,dev]').
PY := .venv/bin/python
export ONNXRUNTIME_NODE_INSTALL := skip
export HF_HUB_OFFLINE := 1
export TRANSFORMERS_OFFLINE := 1

.PHONY: demo test test-python test-web test-browser deps data

deps: .venv/.stamp node_modules/.stamp

.venv/.stamp: pyproject.toml
	test -x $(PY) || python3.11 -m venv .venv
	@echo "installing the Python packages into .venv (pip install -e '.[train,dev]': PyTorch from PyPI, ~3 GB of wheels; minutes)"
	$(PY) -m pip install -q -e '.[train,dev]'
	touch $@

node_modules/.stamp: package.json package-lock.json
	npm ci --no-audit --no-fund
	touch $@

## Start the demo on the shipped model (public/models): Node only.
demo: node_modules/.stamp
	./scripts/demo.sh

## Run every test: Python (pytest), TypeScript (Vitest), browser (headless Chromium).
test: deps test-python test-web test-browser

test-python: .venv/.stamp
	$(PY) -m pytest -q

test-web: node_modules/.stamp
	npm test

# needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium; .ci/run installs it)
test-browser: node_modules/.stamp
	npm run test:browser

## Build the training dataset from ../shared/data into cache/dataset.
data: .venv/.stamp
	.venv/bin/tricmotion data build
