#pragma once
namespace hvio {
/// Version of the runtime; kept equal to hybrid_vio.__version__ (a test checks it).
constexpr const char* kVersion = "0.1.0";
}  // namespace hvio
