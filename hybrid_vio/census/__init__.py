"""The biological census's Python side (docs/census.md): reading a run's animals.csv and
census.json, scoring them against the simulator's truth (``hvio eval census``), the density map
PNG and the animals in run.mcap. The census itself runs in C++ (runtime_cpp/src/census/)."""
