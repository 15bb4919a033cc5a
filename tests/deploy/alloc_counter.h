// A counting global operator new for the test binary that links alloc_counter.cpp: hot paths
// must not allocate. (Defined in its own translation unit so GCC does not pair the inlined
// malloc/free with new/delete and warn.)
#pragma once

namespace formation::deploy::testing {
long long allocation_count();
}
