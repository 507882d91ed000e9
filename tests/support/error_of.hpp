// error_of(fn): runs `fn` and returns the message of the offnet::Error it throws ("" if it does
// not throw), for tests that check what an error names.
#pragma once
#include <string>

#include "offnet/error.hpp"

namespace offnet::test {

template <class F>
std::string error_of(F&& fn) {
    try {
        fn();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

}  // namespace offnet::test
