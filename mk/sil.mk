# SIL harness: the paper's experiments (report), the sensitivity sweep and the speed benchmark.
#
#   make sim        run every paper scenario, write build/report/report.md + figures (holdfast-sil report)
#   make sweep      Case 2 over azimuth rate, thrust rate and initial azimuth (build/sweep/sweep.md)
#   make bench-sil  wall time of one 500 s Case 2 run in-process, median of 5 (printed, never a pass/fail)
#   make faults     the single-failure campaign, fault at 300 s, table of detection times and errors
#   make nav-bound  what any linear controller can reach on a seagoing scenario's sensors (tools/nav_bound.py;
#                   NAV_BOUND_SCN, NAV_BOUND_ARGS, e.g. NAV_BOUND_ARGS='--set sensors.gnss.bias_sigma_m=0')
#   make nav-gain-trial  the bound's Kalman gains written into the core's estimator, over 50 seas beside the
#                   configured ones (tools/nav_gain_trial.py; NAV_TRIAL_SCN, NAV_TRIAL_ARGS, e.g. '--T-a 20')
#   make nav-dropout  what a 10 s GNSS dropout itself costs the vessel, over 100 seas (tools/nav_dropout.py;
#                   NAV_DROPOUT_ARGS, e.g. '--set config.nav.reacq_n=1')
#   make nav-vel-design  velocity-aided (Doppler log) estimator gains designed for a scenario and tried over 20
#                   seas beside the unaided estimator (tools/nav_vel_design.py; NAV_VEL_SCN, NAV_VEL_ARGS)

SIL_RUN := PYTHONPATH=$(abspath sil)$${PYTHONPATH:+:$$PYTHONPATH} $(PY) -m holdfast_sil
SIL_JOBS ?= $(JOBS)

.PHONY: sim sweep bench-sil
sim: $(PY_EXT)
	$(SIL_RUN) report --out $(BUILD)/report --jobs $(SIL_JOBS)

sweep: $(PY_EXT)
	$(SIL_RUN) sweep --out $(BUILD)/sweep --jobs $(SIL_JOBS)

bench-sil: $(PY_EXT)
	$(SIL_RUN) bench --scenario case2-ftc-ado-ads --repeat 5

# The single-failure campaign (issue 10): every fault of the DP2 table in Case 2, the node over the virtual wire,
# fault at FAULT_T s (default 300, after settling); prints the measured figures as a table. CI runs the same rows
# with the fault at 120 s (tests/python/test_fault_campaign.py).
FAULT_T ?= 300
.PHONY: faults
faults: $(PY_EXT)
	$(SIL_RUN).campaign --t-fault $(FAULT_T)

# The at-sea bound (docs/nav.md "The at-sea bound"): the optimal linear estimator and LQG frontier on a linear
# model fitted to the scenario's world; prints the tables, writes build/nav-bound/SCENARIO.json (about 25 s).
NAV_BOUND_SCN ?= seagoing-hs25-est
NAV_BOUND_ARGS ?=
.PHONY: nav-bound
nav-bound: $(PY_EXT)
	$(PY) tools/nav_bound.py $(NAV_BOUND_SCN) $(NAV_BOUND_ARGS) --json $(BUILD)/nav-bound/$(NAV_BOUND_SCN).json

# Kalman-designed estimator gains (D-NAV-12) designed and tried over 50 seas beside the configured ones (docs/nav.md
# "Kalman gains in yaw"): 100 runs, about 20 s.
NAV_TRIAL_SCN ?= seagoing-hs25-est-pid
NAV_TRIAL_ARGS ?=
.PHONY: nav-gain-trial
nav-gain-trial: $(PY_EXT)
	$(PY) tools/nav_gain_trial.py $(NAV_TRIAL_SCN) $(NAV_TRIAL_ARGS) --jobs $(JOBS)

# A GNSS dropout's own cost (docs/nav.md "A GNSS dropout's own cost"): each sea run with and without the dropout,
# the largest distance between the two ships; 400 runs, about 65 s.
NAV_DROPOUT_ARGS ?=
.PHONY: nav-dropout
nav-dropout: $(PY_EXT)
	$(PY) tools/nav_dropout.py $(NAV_DROPOUT_ARGS) --jobs $(JOBS)

# Velocity aiding (D-NAV-14, docs/nav.md "Velocity aiding"): the periodic Kalman design of the aided gains on the
# scenario's fitted world, printed as [config.nav] keys, then 20 seas with and without them: 40 runs, about 15 s.
NAV_VEL_SCN ?= seagoing-hs25-est-dvl
NAV_VEL_ARGS ?=
.PHONY: nav-vel-design
nav-vel-design: $(PY_EXT)
	$(PY) tools/nav_vel_design.py $(NAV_VEL_SCN) $(NAV_VEL_ARGS) --jobs $(JOBS)
