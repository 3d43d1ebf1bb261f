# Simulated tank circuit (configs/bench/tank_circuit.yaml): the tank_survey rig, laps that
# revisit the start; loop closure on (docs/loop_closure.md has the measurements).
base: tank_survey.yaml
name: tank_circuit
loop:
  enabled: true
