// Python bindings of the runtime config: the C++ option table and loader, so that Python's view
// (hybrid_vio.config) is built from the very table that parses, checks and echoes each key.
#include "bindings.h"

namespace hvio::python {

void bindConfig(py::module_& m) {
  m.def(
      "config_table", [] { return toPython(options::describe(RuntimeOptions::table())); },
      "Every runtime config key: key (dotted), type, allowed, min/max or choices, default, doc.");
  m.def(
      "resolve_config",
      [](const std::string& path, const std::vector<std::string>& overrides) {
        return toPython(nlohmann::json::parse(RuntimeOptions::load(path, overrides).toJson()));
      },
      py::arg("path"), py::arg("overrides") = std::vector<std::string>{},
      "Resolve a runtime YAML (its base: chain, then 'section.key=value' overrides) with the C++ "
      "loader; returns every resolved value, as run.json echoes it. Empty path: built-in defaults.");
  m.attr("check_config") = m.attr("resolve_config");  // the name hvio check-config has always called
}

}  // namespace hvio::python
