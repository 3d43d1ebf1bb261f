// Typed errors of the runtime. Library code throws; only main() (hvio-run) and the Python
// bindings translate them (exit codes: docs/conventions.md). Never exit()/abort() in the
// library: it would kill a Python host.
#pragma once

#include <stdexcept>
#include <string>

namespace hvio {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  virtual int exitCode() const { return 5; }
};

/// Bad input data: the message names the file, the field and the value.
class InputError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 1; }
};

/// A config file with an unknown, missing or ill-typed key.
class ConfigError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 3; }
};

/// An ONNX model that breaks its contract, or that ONNX Runtime cannot load.
class ModelError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 4; }
};

/// A failure of the runtime itself (native library missing, solver failure).
class RuntimeFailure : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 5; }
};

}  // namespace hvio
