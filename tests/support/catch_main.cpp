// Our own Catch2 main: Debian's prebuilt Catch2WithMain is amd64-only, and this file
// builds for every target we cross-compile to.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
