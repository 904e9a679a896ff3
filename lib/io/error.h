// Typed errors thrown by the library. Only a tool's main prints them (lib/cli catches them once).
#pragma once

#include <stdexcept>
#include <string>

namespace gh {

// Bad input or a runtime failure: the tool exits with code 1.
class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Bad input in a named file (or "-" for a stream) and, where known, a field (an NPZ key, a PLY property,
// a JSON path). what() is the one-line message "FILE: FIELD MESSAGE", e.g.
// "pose.npz: key 'poses' has shape (3,69), expected (N,72)" (parts left out when empty).
class InputError : public Error {
  public:
    InputError(std::string file, std::string field, const std::string& message);
    const std::string& file() const { return file_; }
    const std::string& field() const { return field_; }
    const std::string& message() const { return message_; }

  private:
    std::string file_;
    std::string field_;
    std::string message_;
};

// A bad command line: the tool exits with code 2.
class UsageError : public Error {
  public:
    using Error::Error;
};

}  // namespace gh
