# Simulated harbour along AQUALOC harbour 01's real path (configs/bench/harbor_aqualoc.yaml):
# the same rig, water and floor as harbor_turbid, so the same settings.
base: harbor_turbid.yaml
name: harbor_aqualoc
