#pragma once
// Test helper: the name of the parameter an InvalidParameter names, or "none" if f() succeeds.
#include "periscale/core/errors.h"

#include <string>

template <class F> std::string invalid_parameter_name(F&& f) {
  try {
    f();
  } catch (const periscale::InvalidParameter& e) {
    return e.parameter();
  }
  return "none";
}
