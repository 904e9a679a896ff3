#include "io/error.h"

namespace gh {
namespace {

std::string Compose(const std::string& file, const std::string& field, const std::string& message) {
    std::string s;
    if (!file.empty()) s += file + ": ";
    if (!field.empty()) s += field + " ";
    return s + message;
}

}  // namespace

InputError::InputError(std::string file, std::string field, const std::string& message)
    : Error(Compose(file, field, message)),
      file_(std::move(file)),
      field_(std::move(field)),
      message_(message) {}

}  // namespace gh
