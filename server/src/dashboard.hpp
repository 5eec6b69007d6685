#pragma once
/// @file
/// The operator's page served at GET / (docs/SERVER.md).

namespace wirefit::server {

/// The whole HTML document; it reads /status itself.
const char* dashboard_html() noexcept;

}  // namespace wirefit::server
