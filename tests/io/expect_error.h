// The check every reading test makes of bad input: f must throw labelmesh::Error (not an ITK or
// other exception) with a one-line message containing needle.
#pragma once

#include "mesher/core/types.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace labelmesh::test {

// Returns the message, "" if f did not throw an Error.
inline std::string expect_error(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected an Error containing '" << needle << "'";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(needle), std::string::npos) << "message: " << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "message has several lines: " << what;
    return what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a labelmesh::Error: " << e.what();
  } catch (...) {
    ADD_FAILURE() << "unknown exception";
  }
  return "";
}

} // namespace labelmesh::test
