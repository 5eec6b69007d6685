#include "wirefit/sim/nomad_world.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "nomad_maps.hpp"  // generated from sim/maps/*.map

namespace wirefit::sim {

const char* obstacle_kind_name(ObstacleKind kind) noexcept {
  switch (kind) {
    case ObstacleKind::wall: return "wall";
    case ObstacleKind::box: return "box";
    case ObstacleKind::pillar: return "pillar";
    case ObstacleKind::plant: return "plant";
    case ObstacleKind::ball: return "ball";
  }
  return "?";
}

double default_height(ObstacleKind kind) noexcept {
  switch (kind) {
    case ObstacleKind::wall: return 2.5;
    case ObstacleKind::box: return 0.75;  // a map gives a box its own height
    case ObstacleKind::pillar: return 2.5;
    case ObstacleKind::plant: return 1.2;
    case ObstacleKind::ball: return 0.2;  // a map gives a ball its radius; height is its diameter
  }
  return 1.0;
}

double default_contrast(ObstacleKind kind) noexcept {
  switch (kind) {
    case ObstacleKind::wall: return 0.6;  // "The walls were similar in colour to the carpet" (6.4.1)
    case ObstacleKind::box: return 0.85;
    case ObstacleKind::pillar: return 0.8;
    case ObstacleKind::plant: return 1.0;
    case ObstacleKind::ball: return 1.0;
  }
  return 1.0;
}

namespace {

struct Keyword {
  const char* name;
  int numbers;
  const char* shape;
};
constexpr Keyword kKeywords[] = {
    {"world", 2, "W H"},           {"wall", 4, "X1 Y1 X2 Y2"},  {"box", 5, "X0 Y0 X1 Y1 HEIGHT"},
    {"pillar", 3, "X Y R"},        {"plant", 3, "X Y R"},       {"ball", 3, "X Y R"},
    {"tile", 4, "X0 Y0 X1 Y1"},    {"start", 3, "X Y HEADING_DEGREES"},
};

double distance_to_segment(const Segment& s, double x, double y) noexcept {
  const double vx = s.x2 - s.x1, vy = s.y2 - s.y1, wx = x - s.x1, wy = y - s.y1;
  const double len2 = vx * vx + vy * vy;
  const double t = len2 > 0.0 ? std::clamp((wx * vx + wy * vy) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(wx - t * vx, wy - t * vy);
}

double distance_to_rect(const Rect& r, double x, double y) noexcept {
  const double dx = std::max({r.x0 - x, 0.0, x - r.x1}), dy = std::max({r.y0 - y, 0.0, y - r.y1});
  return std::hypot(dx, dy);
}

}  // namespace

World World::parse(std::string_view text, const std::string& source) {
  World w;
  bool have_world = false, have_start = false;
  std::istringstream in{std::string(text)};
  std::string line;
  int number = 0;
  auto fail = [&](const std::string& what) {
    throw std::invalid_argument(source + " line " + std::to_string(number) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::string keyword;
    if (!(words >> keyword)) continue;
    const Keyword* k = nullptr;
    for (const Keyword& candidate : kKeywords) {
      if (keyword == candidate.name) k = &candidate;
    }
    if (k == nullptr) {
      fail("unknown keyword '" + keyword + "' (world, wall, box, pillar, plant, ball, tile, start)");
    }
    std::vector<double> v;
    for (std::string word; words >> word;) {
      std::size_t used = 0;
      double value = 0.0;
      try {
        value = std::stod(word, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != word.size() || !std::isfinite(value)) fail("'" + word + "' is not a number");
      v.push_back(value);
    }
    if (static_cast<int>(v.size()) != k->numbers) {
      fail("'" + keyword + "' needs " + std::to_string(k->numbers) + " numbers (" + k->shape + "), got " +
           std::to_string(v.size()));
    }
    if (keyword == "world") {
      if (have_world) fail("a second 'world' line");
      if (!(v[0] >= 1.0 && v[1] >= 1.0 && v[0] <= 1000.0 && v[1] <= 1000.0)) {
        fail("the world must be between 1 m and 1000 m on each side");
      }
      w.width_ = v[0];
      w.height_ = v[1];
      have_world = true;
      continue;
    }
    if (!have_world) fail("the first line must be 'world W H'");
    auto inside = [&](double x, double y) {
      if (x < 0.0 || y < 0.0 || x > w.width_ || y > w.height_) {
        fail("point (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside the world");
      }
    };
    Obstacle o;
    if (keyword == "wall") {
      inside(v[0], v[1]);
      inside(v[2], v[3]);
      if (v[0] == v[2] && v[1] == v[3]) fail("a wall needs two different ends");
      o.kind = ObstacleKind::wall;
      o.segment = {v[0], v[1], v[2], v[3]};
    } else if (keyword == "box" || keyword == "tile") {
      inside(v[0], v[1]);
      inside(v[2], v[3]);
      if (!(v[0] < v[2] && v[1] < v[3])) fail("'" + keyword + "' needs X0 < X1 and Y0 < Y1");
      const Rect r{v[0], v[1], v[2], v[3]};
      if (keyword == "tile") {
        w.tiles_.push_back(r);
        continue;
      }
      if (!(v[4] > 0.0 && v[4] <= 10.0)) fail("a box's height must be in (0, 10] m");
      o.kind = ObstacleKind::box;
      o.rect = r;
      o.height = v[4];
    } else if (keyword == "start") {
      inside(v[0], v[1]);
      w.start_x_ = v[0];
      w.start_y_ = v[1];
      w.start_heading_ = v[2] * std::numbers::pi / 180.0;
      have_start = true;
      continue;
    } else {  // pillar, plant, ball
      inside(v[0], v[1]);
      if (!(v[2] > 0.0 && v[2] <= 5.0)) fail("a radius must be in (0, 5] m");
      o.kind = keyword == "pillar" ? ObstacleKind::pillar
               : keyword == "plant" ? ObstacleKind::plant
                                    : ObstacleKind::ball;
      o.circle = {v[0], v[1], v[2]};
      if (o.kind == ObstacleKind::ball) o.height = 2.0 * v[2];
    }
    if (o.height == 0.0) o.height = default_height(o.kind);
    o.contrast = default_contrast(o.kind);
    if (o.kind == ObstacleKind::ball) w.balls_.push_back(w.obstacles_.size());
    w.obstacles_.push_back(o);
  }
  if (!have_world) throw std::invalid_argument(source + ": no 'world W H' line");
  if (!have_start) throw std::invalid_argument(source + ": no 'start X Y HEADING' line");
  // The outer walls.
  const double W = w.width_, H = w.height_;
  for (const Segment& s : {Segment{0, 0, W, 0}, Segment{W, 0, W, H}, Segment{W, H, 0, H}, Segment{0, H, 0, 0}}) {
    Obstacle o;
    o.kind = ObstacleKind::wall;
    o.segment = s;
    o.height = default_height(ObstacleKind::wall);
    o.contrast = default_contrast(ObstacleKind::wall);
    w.obstacles_.push_back(o);
  }
  return w;
}

World World::load(const std::string& name_or_path) {
  if (const char* text = builtin_nomad_map(name_or_path); text != nullptr) {
    return parse(text, name_or_path + ".map");
  }
  std::ifstream file(name_or_path);
  if (!file) {
    std::string names;
    for (const auto& n : builtin_names()) names += (names.empty() ? "" : ", ") + n;
    throw std::invalid_argument("map '" + name_or_path + "' is neither a built-in map (" + names +
                                ") nor a readable file");
  }
  std::ostringstream text;
  text << file.rdbuf();
  if (text.str().size() > 1000000) throw std::invalid_argument(name_or_path + ": a map file is at most 1 MB");
  return parse(text.str(), name_or_path);
}

std::size_t World::add_ball(double x, double y, double r) {
  Obstacle o;
  o.kind = ObstacleKind::ball;
  o.circle = {x, y, r};
  o.height = 2.0 * r;
  o.contrast = default_contrast(ObstacleKind::ball);
  balls_.push_back(obstacles_.size());
  obstacles_.push_back(o);
  return balls_.size() - 1;
}

std::vector<std::string> World::builtin_names() { return builtin_nomad_map_names(); }

double World::clearance(double x, double y) const noexcept {
  double best = 1e300;
  for (const Obstacle& o : obstacles_) {
    double d = 0.0;
    switch (o.kind) {
      case ObstacleKind::ball: continue;
      case ObstacleKind::wall: d = distance_to_segment(o.segment, x, y); break;
      case ObstacleKind::box: d = distance_to_rect(o.rect, x, y); break;
      default: d = std::max(0.0, std::hypot(x - o.circle.x, y - o.circle.y) - o.circle.r); break;
    }
    best = std::min(best, d);
  }
  return best;
}

std::optional<Crossing> World::cross(const Obstacle& o, double x, double y, double dx, double dy,
                                     double range) noexcept {
  switch (o.kind) {
    case ObstacleKind::wall: {
      // p + s d = a + t (b - a): solve for s >= 0, t in [0, 1].
      const double ex = o.segment.x2 - o.segment.x1, ey = o.segment.y2 - o.segment.y1;
      const double denom = dx * ey - dy * ex;
      if (std::abs(denom) < 1e-12) return std::nullopt;
      const double wx = o.segment.x1 - x, wy = o.segment.y1 - y;
      const double s = (wx * ey - wy * ex) / denom, t = (wx * dy - wy * dx) / denom;
      if (s < 0.0 || s > range || t < 0.0 || t > 1.0) return std::nullopt;
      return Crossing{s, s};
    }
    case ObstacleKind::box: {
      double lo = 0.0, hi = range;
      const double origin[2] = {x, y}, dir[2] = {dx, dy}, a[2] = {o.rect.x0, o.rect.y0},
                   b[2] = {o.rect.x1, o.rect.y1};
      for (int i = 0; i < 2; ++i) {
        if (std::abs(dir[i]) < 1e-12) {
          if (origin[i] < a[i] || origin[i] > b[i]) return std::nullopt;
          continue;
        }
        double t0 = (a[i] - origin[i]) / dir[i], t1 = (b[i] - origin[i]) / dir[i];
        if (t0 > t1) std::swap(t0, t1);
        lo = std::max(lo, t0);
        hi = std::min(hi, t1);
        if (lo > hi) return std::nullopt;
      }
      return Crossing{lo, hi};
    }
    default: {
      const double px = x - o.circle.x, py = y - o.circle.y;
      const double b = px * dx + py * dy, c = px * px + py * py - o.circle.r * o.circle.r;
      const double disc = b * b - c;
      if (disc < 0.0) return std::nullopt;
      const double root = std::sqrt(disc), s1 = -b - root, s2 = -b + root;
      if (s2 < 0.0) return std::nullopt;
      const double entry = std::max(0.0, s1);
      if (entry > range) return std::nullopt;
      return Crossing{entry, s2};
    }
  }
}

bool World::carpet(double x, double y) const noexcept {
  for (const Rect& t : tiles_) {
    if (t.contains(x, y)) return false;
  }
  return true;
}

}  // namespace wirefit::sim
