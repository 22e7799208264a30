#pragma once
// Whether this test binary is built with AddressSanitizer (CI's second pass, -DFEEDTUNE_SANITIZE):
// suites whose statistics need long runs shorten them there and keep the memory and
// undefined-behaviour checks (each says what it shortens). GCC defines __SANITIZE_ADDRESS__;
// clang before 16 says it only through __has_feature.

namespace feedtune::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

}  // namespace feedtune::testing
