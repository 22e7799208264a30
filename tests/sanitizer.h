#pragma once
// Whether this test binary is built with AddressSanitizer (CI's second pass, -DFEEDTUNE_SANITIZE):
// suites whose statistics need long runs shorten them there and keep the memory and
// undefined-behaviour checks (each says what it shortens).

namespace feedtune::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

}  // namespace feedtune::testing
