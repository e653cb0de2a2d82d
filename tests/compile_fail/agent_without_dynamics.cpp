// expect: every agent needs a dynamics function
// A vehicle type without a dynamics function must be refused by Team with a
// message that names the requirement it misses (STYLE.md item 13).
#include <cotrack/ocp/team.hpp>

struct Glider {
  static constexpr int nx = 6, nu = 1;
  static constexpr int ip = 0, iq = 0, iv = 3, iw = 0, ig = 5;
};

int main() {
  cotrack::Team<Glider> team{Glider{}};
  return team.size;
}
