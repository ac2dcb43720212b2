// Identification's errors are the host core's (core/common/expected.hpp).
#pragma once

#include "core/common/expected.hpp"

namespace motorlab::ident {
using motorlab::Error;
using motorlab::Expected;
using motorlab::makeError;
}  // namespace motorlab::ident
