#include "envs/manip/manip_world.h"

#include <ode/ode.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>

#include "core/error.h"

namespace itorl::envs {
namespace {

// What a geom is, kept in its user data.
enum Part : intptr_t { kTable = 1, kPalm = 2, kFinger0 = 3, kFinger1 = 4, kObject0 = 10 };

intptr_t part_of(dGeomID g) { return reinterpret_cast<intptr_t>(dGeomGetData(g)); }
bool is_gripper(intptr_t p) { return p == kPalm || p == kFinger0 || p == kFinger1; }

constexpr double kFingerMass = 0.05;
constexpr double kFingerX = 2 * ManipWorld::kPalmHalfX, kFingerY = 0.01,
                 kFingerZ = ManipWorld::kFingerHeight;
constexpr double kPalmX = 2 * ManipWorld::kPalmHalfX, kPalmY = 2 * ManipWorld::kGripperHalfY,
                 kPalmZ = 0.02;
static_assert(ManipWorld::kFingerOpen + kFingerY / 2 <= ManipWorld::kGripperHalfY,
              "the open fingers stay inside the gripper's footprint");
constexpr double kTableThickness = 0.05;
constexpr int kMaxContacts = 8;         // per pair (box-box gives up to 8)
constexpr double kCentringForce = 200;  // N: the centring servo's force limit (stiff)
constexpr double kCentringRate = 20;    // 1/s: how fast it returns the fingers' midpoint

}  // namespace

namespace {
std::atomic<int64_t> solver_messages{0};

// ODE's messages are warnings its LCP solver recovers from (degenerate contact sets print
// "LCP internal error, s <= 0" now and then); counted, not printed into a training's output.
void count_message(int, const char*, va_list) { solver_messages.fetch_add(1); }

// ODE's errors and debug checks are bugs in the calling code; its default handler exits
// without saying whose. Said as itorl's, then aborted as ODE would.
[[noreturn]] void fatal(int number, const char* format, va_list args) {
  std::fprintf(stderr, "itorl: internal error: ODE error %d: ", number);
  std::vfprintf(stderr, format, args);
  std::fprintf(stderr, " (a bug: please report it)\n");
  std::abort();
}
void fatal_handler(int number, const char* format, va_list args) { fatal(number, format, args); }
}  // namespace

int64_t ode_solver_messages() { return solver_messages.load(); }

void ensure_ode_thread() {
  static std::once_flag once;
  std::call_once(once, [] {
    dInitODE2(0);
    dSetMessageHandler(&count_message);
    dSetErrorHandler(&fatal_handler);
    dSetDebugHandler(&fatal_handler);
  });
  thread_local bool allocated = false;
  if (!allocated) {
    if (!dAllocateODEDataForThread(dAllocateMaskAll))
      throw core::Error("", "ode", "ODE could not allocate its per-thread data");
    allocated = true;
  }
}

struct ManipWorld::Ode {
  dWorldID world = nullptr;
  // The world's own step threading (one thread: its own). Without it every world shares ODE's
  // one process-wide default, whose job list two worlds stepped at once on two threads
  // corrupt (ODE asserts and the process ends).
  dThreadingImplementationID threading = nullptr;
  dSpaceID space = nullptr;
  dJointGroupID contacts = nullptr;
  dGeomID table = nullptr;
  dBodyID palm = nullptr;
  dBodyID finger[2] = {nullptr, nullptr};
  dJointID slider[2] = {nullptr, nullptr};
  std::vector<dBodyID> object;
  const ManipOptions* options = nullptr;
  ManipContacts* touched = nullptr;  // while colliding

  ~Ode() {
    if (contacts) dJointGroupDestroy(contacts);
    if (space) dSpaceDestroy(space);  // destroys its geoms
    if (world) {
      dWorldSetStepThreadingImplementation(world, nullptr, nullptr);
      dWorldDestroy(world);  // and its bodies and joints
    }
    if (threading) dThreadingFreeImplementation(threading);
  }

  static void near(void* data, dGeomID a, dGeomID b) {
    auto* o = static_cast<Ode*>(data);
    const intptr_t pa = part_of(a), pb = part_of(b);
    if (is_gripper(pa) && is_gripper(pb)) return;  // the gripper's own parts
    const dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
    const auto dynamic = [](dBodyID body) { return body && !dBodyIsKinematic(body); };
    if (!dynamic(ba) && !dynamic(bb)) return;  // the palm against the table: nothing to solve
    dContact contact[kMaxContacts];
    std::memset(contact, 0, sizeof contact);  // FACTS.md: zero every dContact
    const int n = dCollide(a, b, kMaxContacts, &contact[0].geom, sizeof(dContact));
    if (n == 0) return;
    const bool grip = is_gripper(pa) || is_gripper(pb);
    if (grip && o->touched) {
      const intptr_t obj = is_gripper(pa) ? pb : pa;
      if (obj >= kObject0) o->touched->gripper_touched[static_cast<size_t>(obj - kObject0)] = true;
    } else if (o->touched && pa >= kObject0 && pb >= kObject0) {
      const int i = static_cast<int>(pa - kObject0), j = static_cast<int>(pb - kObject0);
      o->touched->object_pairs |= ManipContacts::pair_bit(i, j) | ManipContacts::pair_bit(j, i);
    }
    const double mu = grip ? o->options->friction : o->options->object_friction;
    for (int i = 0; i < n; ++i) {
      dSurfaceParameters& s = contact[i].surface;
      s.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
      s.mu = mu;
      s.soft_erp = 0.5;
      s.soft_cfm = 1e-4;
      const dJointID j = dJointCreateContact(o->world, o->contacts, &contact[i]);
      dJointAttach(j, ba, bb);
    }
  }
};

ManipWorld::ManipWorld(const ManipOptions& options) : options_(options), ode_(new Ode) {
  validate(options_);
  ensure_ode_thread();
  Ode& o = *ode_;
  o.options = &options_;
  o.world = dWorldCreate();
  o.threading = dThreadingAllocateSelfThreadedImplementation();
  if (!o.threading) throw core::Error("", "ode", "ODE could not allocate a world's threading");
  dWorldSetStepThreadingImplementation(o.world, dThreadingImplementationGetFunctions(o.threading),
                                       o.threading);
  dWorldSetGravity(o.world, 0, 0, -9.81);
  dWorldSetERP(o.world, 0.2);
  dWorldSetCFM(o.world, 1e-6);
  dWorldSetAutoDisableFlag(o.world, 0);  // FACTS.md: a sleeping body is state outside state()
  dWorldSetContactSurfaceLayer(o.world, 0.0005);
  dWorldSetContactMaxCorrectingVel(o.world, 1.0);
  o.space = dSimpleSpaceCreate(nullptr);  // a fixed geom order: collisions in a fixed order
  o.contacts = dJointGroupCreate(0);

  o.table = dCreateBox(o.space, options_.table_x, options_.table_y, kTableThickness);
  dGeomSetPosition(o.table, 0, 0, -kTableThickness / 2);
  dGeomSetData(o.table, reinterpret_cast<void*>(kTable));

  o.palm = dBodyCreate(o.world);
  dBodySetKinematic(o.palm);
  const dGeomID palm_geom = dCreateBox(o.space, kPalmX, kPalmY, kPalmZ);
  dGeomSetBody(palm_geom, o.palm);
  dGeomSetData(palm_geom, reinterpret_cast<void*>(kPalm));
  dBodySetPosition(o.palm, 0, 0, options_.hover);

  for (int f = 0; f < 2; ++f) {
    const double side = f == 0 ? 1.0 : -1.0;
    o.finger[f] = dBodyCreate(o.world);
    dMass m;
    dMassSetBoxTotal(&m, kFingerMass, kFingerX, kFingerY, kFingerZ);
    dBodySetMass(o.finger[f], &m);
    const dGeomID g = dCreateBox(o.space, kFingerX, kFingerY, kFingerZ);
    dGeomSetBody(g, o.finger[f]);
    dGeomSetData(g, reinterpret_cast<void*>(f == 0 ? kFinger0 : kFinger1));
    dBodySetPosition(o.finger[f], 0, side * kFingerOpen, options_.hover - kFingerDrop);
  }
  // The two fingers move as one parallel-jaw mechanism: finger 1 slides on finger 0 (the squeeze:
  // a velocity motor whose force limit is finger_force), finger 0 on the palm (the centring: a
  // stiff velocity servo that keeps the pair's midpoint at the palm's centre). Two sliders on the
  // palm, each with its own squeeze, would leave the pair free to slide together along y: the
  // grasped cube then drifts to a finger's stop whenever the palm accelerates along y.
  // Both sliders are attached open, where their positions are 0.
  o.slider[0] = dJointCreateSlider(o.world, nullptr);
  dJointAttach(o.slider[0], o.finger[0], o.palm);
  dJointSetSliderAxis(o.slider[0], 0, 1, 0);  // position: finger 0's offset - kFingerOpen
  // Finger 0's own stops are wider than the gap's, so that the two never bind at once.
  dJointSetSliderParam(o.slider[0], dParamLoStop, -(kFingerOpen - 0.001));
  dJointSetSliderParam(o.slider[0], dParamHiStop, 0.01);
  dJointSetSliderParam(o.slider[0], dParamFMax, kCentringForce);
  o.slider[1] = dJointCreateSlider(o.world, nullptr);
  dJointAttach(o.slider[1], o.finger[1], o.finger[0]);
  dJointSetSliderAxis(o.slider[1], 0, -1, 0);  // position: the fingers' gap - the open gap
  dJointSetSliderParam(o.slider[1], dParamLoStop, -2 * (kFingerOpen - kFingerClosed));
  dJointSetSliderParam(o.slider[1], dParamHiStop, 0.0);
  dJointSetSliderParam(o.slider[1], dParamFMax, options_.finger_force);
  // ODE's documented jump: a motor driving a joint away from the stop it rests on (closing
  // from open) gets far too much force for one step unless the fudge factor is lowered.
  for (dJointID j : o.slider) dJointSetSliderParam(j, dParamFudgeFactor, 0.05);

  const double s = options_.object_size;
  for (int i = 0; i < options_.objects; ++i) {
    const dBodyID b = dBodyCreate(o.world);
    dMass m;
    dMassSetBoxTotal(&m, options_.object_mass, s, s, s);
    dBodySetMass(b, &m);
    const dGeomID g = dCreateBox(o.space, s, s, s);
    dGeomSetBody(g, b);
    dGeomSetData(g, reinterpret_cast<void*>(kObject0 + i));
    o.object.push_back(b);
  }
  std::vector<Eigen::Vector2d> row;  // until the first reset: in a row along y, 8 cm apart
  for (int i = 0; i < options_.objects; ++i)
    row.emplace_back(0.0, (i - (options_.objects - 1) / 2.0) * 0.08);
  reset(Eigen::Vector3d(0, 0, options_.hover), row);
}

ManipWorld::~ManipWorld() = default;

namespace {
void set_body(dBodyID b, const Eigen::Vector3d& p) {
  dBodySetPosition(b, p.x(), p.y(), p.z());
  const dQuaternion identity = {1, 0, 0, 0};
  dBodySetQuaternion(b, identity);
  dBodySetLinearVel(b, 0, 0, 0);
  dBodySetAngularVel(b, 0, 0, 0);
  dBodySetForce(b, 0, 0, 0);
  dBodySetTorque(b, 0, 0, 0);
}
Eigen::Vector3d position(dBodyID b) {
  const dReal* p = dBodyGetPosition(b);
  return {p[0], p[1], p[2]};
}
}  // namespace

Eigen::Vector3d ManipWorld::clamp_palm(const Eigen::Vector3d& p) const {
  const double hx = options_.table_x / 2, hy = options_.table_y / 2;
  return {std::clamp(p.x(), -hx, hx), std::clamp(p.y(), -hy, hy),
          std::clamp(p.z(), kPalmMinZ, kPalmMaxZ)};
}

void ManipWorld::reset(const Eigen::Vector3d& palm, const std::vector<Eigen::Vector2d>& objects) {
  if (static_cast<int>(objects.size()) != options_.objects)
    throw core::Error("", "task.start",
                      "expected " + std::to_string(options_.objects) + " objects, got " +
                          std::to_string(objects.size()));
  ensure_ode_thread();
  Ode& o = *ode_;
  const Eigen::Vector3d p = clamp_palm(palm);
  set_body(o.palm, p);
  for (int f = 0; f < 2; ++f)
    set_body(o.finger[f], p + Eigen::Vector3d(0, (f == 0 ? 1 : -1) * kFingerOpen, -kFingerDrop));
  for (size_t i = 0; i < objects.size(); ++i)
    set_body(o.object[i], {objects[i].x(), objects[i].y(), options_.object_size / 2});
  dJointGroupEmpty(o.contacts);
}

ManipContacts ManipWorld::advance(const Eigen::Vector3d& delta, bool open) {
  ensure_ode_thread();
  Ode& o = *ode_;
  ManipContacts contacts;
  contacts.gripper_touched.assign(static_cast<size_t>(options_.objects), false);
  const Eigen::Vector3d from = palm(), to = clamp_palm(from + delta);
  const Eigen::Vector3d v = (to - from) / options_.control_period;
  // Each finger at finger_speed: the gap at twice it.
  dJointSetSliderParam(o.slider[1], dParamVel,
                       open ? 2 * options_.finger_speed : -2 * options_.finger_speed);
  const double dt = options_.control_period / options_.substeps;
  o.touched = &contacts;
  for (int s = 0; s < options_.substeps; ++s) {
    dBodySetLinearVel(o.palm, v.x(), v.y(), v.z());
    dBodySetAngularVel(o.palm, 0, 0, 0);
    // Finger 0 follows half the gap's rate, and returns the midpoint to the palm's centre.
    const double midpoint =
        (position(o.finger[0]).y() + position(o.finger[1]).y()) / 2 - position(o.palm).y();
    dJointSetSliderParam(o.slider[0], dParamVel,
                         dJointGetSliderPositionRate(o.slider[1]) / 2 - kCentringRate * midpoint);
    dSpaceCollide(o.space, &o, &Ode::near);
    dWorldStep(o.world, dt);
    dJointGroupEmpty(o.contacts);
  }
  o.touched = nullptr;
  dBodySetLinearVel(o.palm, 0, 0, 0);  // the palm holds still between commands
  return contacts;
}

Eigen::Vector3d ManipWorld::palm() const { return position(ode_->palm); }

Eigen::Vector3d ManipWorld::object(int i) const {
  return position(ode_->object.at(static_cast<size_t>(i)));
}

Eigen::Vector2d ManipWorld::finger_offsets() const {
  const Eigen::Vector3d p = palm();
  return {position(ode_->finger[0]).y() - p.y(), p.y() - position(ode_->finger[1]).y()};
}

double ManipWorld::object_speed(int i) const {
  const dReal* v = dBodyGetLinearVel(ode_->object.at(static_cast<size_t>(i)));
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

int ManipWorld::state_size() const { return 3 + 13 * (2 + options_.objects); }

std::vector<double> ManipWorld::state() const {
  const Ode& o = *ode_;
  std::vector<double> s;
  s.reserve(static_cast<size_t>(state_size()));
  const dReal* p = dBodyGetPosition(o.palm);
  s.insert(s.end(), p, p + 3);
  const auto body = [&](dBodyID b) {
    const dReal* x = dBodyGetPosition(b);
    const dReal* q = dBodyGetQuaternion(b);
    const dReal* v = dBodyGetLinearVel(b);
    const dReal* w = dBodyGetAngularVel(b);
    s.insert(s.end(), x, x + 3);
    s.insert(s.end(), q, q + 4);
    s.insert(s.end(), v, v + 3);
    s.insert(s.end(), w, w + 3);
  };
  body(o.finger[0]);
  body(o.finger[1]);
  for (dBodyID b : o.object) body(b);
  return s;
}

void ManipWorld::set_state(const std::vector<double>& s, const char* what) {
  if (static_cast<int>(s.size()) != state_size())
    throw core::Error("", what,
                      "a manipulation state of " + std::to_string(options_.objects) +
                          " objects has " + std::to_string(state_size()) + " values, got " +
                          std::to_string(s.size()));
  for (size_t i = 0; i < s.size(); ++i)
    if (!std::isfinite(s[i]))
      throw core::Error("", what, "value " + std::to_string(i) + " is not finite");
  ensure_ode_thread();
  Ode& o = *ode_;
  dBodySetPosition(o.palm, s[0], s[1], s[2]);
  dBodySetLinearVel(o.palm, 0, 0, 0);
  size_t k = 3;
  const auto body = [&](dBodyID b) {
    dBodySetPosition(b, s[k], s[k + 1], s[k + 2]);
    const dQuaternion q = {s[k + 3], s[k + 4], s[k + 5], s[k + 6]};
    dBodySetQuaternion(b, q);
    dBodySetLinearVel(b, s[k + 7], s[k + 8], s[k + 9]);
    dBodySetAngularVel(b, s[k + 10], s[k + 11], s[k + 12]);
    dBodySetForce(b, 0, 0, 0);
    dBodySetTorque(b, 0, 0, 0);
    k += 13;
  };
  body(o.finger[0]);
  body(o.finger[1]);
  for (dBodyID b : o.object) body(b);
  dJointGroupEmpty(o.contacts);
}

}  // namespace itorl::envs
