#pragma once
/// @file
/// The Nomad 200's world (thesis Chapter 6): a flat carpeted floor with
/// walls, boxes (desks, cabinets), round pillars, potted plants, floor
/// patches that are not carpet, and loose balls, read from a small map file
/// (docs/NOMAD.md). Every obstacle satisfies the ground-plane constraint of
/// §6.2: it is its footprint raised to its height, so the camera's view of
/// the floor is blocked exactly where the footprint's walls are.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace wirefit::sim {

/// What an obstacle is; each kind has a height and a colour contrast with
/// the carpet (1: nothing like carpet; walls are "similar in colour to the
/// carpet", §6.4.1).
enum class ObstacleKind { wall, box, pillar, plant, ball };
const char* obstacle_kind_name(ObstacleKind kind) noexcept;

struct Circle {
  double x = 0.0, y = 0.0, r = 0.0;
};
struct Segment {
  double x1 = 0.0, y1 = 0.0, x2 = 0.0, y2 = 0.0;
};
struct Rect {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;  ///< x0 < x1, y0 < y1
  bool contains(double x, double y) const noexcept { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

struct Obstacle {
  ObstacleKind kind = ObstacleKind::wall;
  Segment segment;  ///< wall
  Rect rect;        ///< box
  Circle circle;    ///< pillar, plant, ball
  double height = 0.0;    ///< metres
  double contrast = 1.0;  ///< mismatch with the carpet template seen on its surface
};

/// Where a horizontal ray (origin, unit direction) meets an obstacle's
/// footprint: entry and exit distances along the ray (entry may be 0 when
/// the origin is inside).
struct Crossing {
  double entry = 0.0, exit = 0.0;
};

class World {
 public:
  /// Parse a map. `source` names it in messages ("office.map line 4: …").
  /// Throws std::invalid_argument with the file, line and what is wrong.
  static World parse(std::string_view text, const std::string& source);
  /// A shipped map by name (office, corridor, room) or a file path.
  /// Throws std::invalid_argument (unknown name, unreadable or malformed file).
  static World load(const std::string& name_or_path);
  /// Names of the maps built in.
  static std::vector<std::string> builtin_names();

  double width() const noexcept { return width_; }
  double height() const noexcept { return height_; }
  double start_x() const noexcept { return start_x_; }
  double start_y() const noexcept { return start_y_; }
  double start_heading() const noexcept { return start_heading_; }  ///< radians
  const std::vector<Obstacle>& obstacles() const noexcept { return obstacles_; }
  const std::vector<Rect>& tiles() const noexcept { return tiles_; }
  /// The balls' indices in `obstacles()`; balls move (they are pushed, placed).
  const std::vector<std::size_t>& balls() const noexcept { return balls_; }
  Obstacle& obstacle(std::size_t i) { return obstacles_.at(i); }
  /// Add a loose ball; returns its index in `balls()`.
  std::size_t add_ball(double x, double y, double r);

  /// Distance from (x, y) to the nearest fixed obstacle's footprint (balls
  /// excluded), 0 inside one.
  double clearance(double x, double y) const noexcept;
  /// First crossing of the ray from (x, y) along unit (dx, dy) with
  /// obstacle `o`'s footprint, if any within `range`.
  static std::optional<Crossing> cross(const Obstacle& o, double x, double y, double dx, double dy,
                                       double range) noexcept;
  /// Whether floor point (x, y) is carpet (not a tile).
  bool carpet(double x, double y) const noexcept;

 private:
  double width_ = 0.0, height_ = 0.0;
  double start_x_ = 0.0, start_y_ = 0.0, start_heading_ = 0.0;
  std::vector<Obstacle> obstacles_;
  std::vector<Rect> tiles_;
  std::vector<std::size_t> balls_;
};

/// Height and contrast of each kind (docs/NOMAD.md).
double default_height(ObstacleKind kind) noexcept;
double default_contrast(ObstacleKind kind) noexcept;

}  // namespace wirefit::sim
