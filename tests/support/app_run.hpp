// The App's life in a test: Init, Arm, Run, Shutdown, each step checked.
#pragma once

#include "firmware_like/app/app.hpp"
#include "test_support.hpp"

namespace swba::test {

// Runs `app` on `config` to its end and shuts it down; returns how the run ended. A failed
// Init shows the config error's text.
inline app::RunEnd RunApp(app::App& app, const app::AppConfig& config) {
  app::ConfigError err;
  const Status s = app.Init(config, &err);
  INFO(err.text);
  REQUIRE_OK(s);
  REQUIRE_OK(app.Arm());
  const app::RunEnd end = app.Run();
  REQUIRE_OK(app.Shutdown());
  return end;
}

}  // namespace swba::test
