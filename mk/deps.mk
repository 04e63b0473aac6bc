# Install step: apt packages and the in-tree Python venv. Idempotent; stamps live in $(BUILD)/stamps.
# Package lists: tools/deps/apt.txt (Debian) and sil/requirements.txt (pinned PyPI wheels).

APT_LIST := tools/deps/apt.txt
PIP_REQ := sil/requirements.txt
PIP_REQ_NODEPS := sil/requirements-nodeps.txt
STAMPS ?= $(BUILD)/stamps

.PHONY: deps
deps: $(STAMPS)/apt $(STAMPS)/venv

$(STAMPS)/apt: $(APT_LIST)
	@mkdir -p $(STAMPS)
	@pkgs="$$(grep -v '^\s*#' $(APT_LIST) | xargs)"; \
	missing="$$(for p in $$pkgs; do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done | xargs)"; \
	if [ -n "$$missing" ]; then \
	  echo "deps: apt-get install $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q $$missing; \
	fi
	@touch $@

$(STAMPS)/venv: $(PIP_REQ) $(PIP_REQ_NODEPS) sil/pyproject.toml | $(STAMPS)/apt
	@mkdir -p $(STAMPS)
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r $(PIP_REQ)
	$(PY) -m pip install -q --disable-pip-version-check --no-deps -r $(PIP_REQ_NODEPS)
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e sil
	@touch $@
