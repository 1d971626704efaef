// pybind11 bindings of the tracker core: `from map_tracking.tracking import Tracker, ...`.
// Names follow Python conventions (snake_case methods); fields keep their C++ names.
#include <limits>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map_tracking/tracking/linear_assignment.h>
#include <map_tracking/tracking/tracker.h>

namespace py = pybind11;
using namespace map_tracking::tracking;

namespace
{
template <typename T>
T fromKwargs(const py::kwargs& kwargs)
{
  T value;
  py::object self = py::cast(&value, py::return_value_policy::reference);
  for (const auto& item : kwargs)
  {
    if (!py::hasattr(self, item.first))
      throw py::key_error("unknown field '" + py::str(item.first).cast<std::string>() + "'");
    py::setattr(self, item.first, item.second);
  }
  return value;
}

// TrackerConfig's fields that are configs of their own (tracker.h). Their fields are parameters too, of the same
// flat names as the rest (config/tracker.yaml's keys): TrackerConfig(n_init=2) sets track.n_init.
const char* const kNestedConfigs[] = {"kalman", "track"};

TrackerConfig trackerConfigFromKwargs(const py::kwargs& kwargs)
{
  TrackerConfig value;
  py::object self = py::cast(&value, py::return_value_policy::reference);
  for (const auto& item : kwargs)
  {
    py::object owner = self;
    if (!py::hasattr(self, item.first))
      for (const char* nested : kNestedConfigs)
        if (py::hasattr(self.attr(nested), item.first))
          owner = self.attr(nested);
    if (!py::hasattr(owner, item.first))
      throw py::key_error("unknown field '" + py::str(item.first).cast<std::string>() + "'");
    py::setattr(owner, item.first, item.second);
  }
  return value;
}

// Builds a batch from arrays without a Python loop (the benchmark and large scenarios).
DetectionBatch batchFromArrays(double stamp, const std::string& camera, const std::string& detector,
                               const py::object& labels,
                               py::array_t<double, py::array::c_style | py::array::forcecast> positions,
                               const py::object& covariances, const py::object& embeddings,
                               const py::object& indices)
{
  if (positions.ndim() != 2 || positions.shape(1) != 3)
    throw py::value_error("positions must have shape (N, 3)");
  const py::ssize_t n = positions.shape(0);
  DetectionBatch batch;
  batch.stamp = stamp;
  batch.camera = camera;
  batch.detector = detector;
  batch.detections.resize(static_cast<std::size_t>(n));
  auto p = positions.unchecked<2>();
  std::vector<std::string> label_list;
  if (py::isinstance<py::str>(labels))
    label_list.assign(static_cast<std::size_t>(n), labels.cast<std::string>());
  else
    label_list = labels.cast<std::vector<std::string>>();
  if (static_cast<py::ssize_t>(label_list.size()) != n)
    throw py::value_error("labels must be a str or a list of N str");
  for (py::ssize_t i = 0; i < n; ++i)
  {
    Detection& d = batch.detections[static_cast<std::size_t>(i)];
    d.position = Eigen::Vector3d(p(i, 0), p(i, 1), p(i, 2));
    d.label = label_list[static_cast<std::size_t>(i)];
    d.index = i;
  }
  if (!covariances.is_none())
  {
    auto c = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(covariances);
    if (!c || c.ndim() != 3 || c.shape(0) != n || c.shape(1) != 3 || c.shape(2) != 3)
      throw py::value_error("covariances must have shape (N, 3, 3)");
    auto cv = c.unchecked<3>();
    for (py::ssize_t i = 0; i < n; ++i)
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
          batch.detections[static_cast<std::size_t>(i)].covariance(r, k) = cv(i, r, k);
  }
  if (!embeddings.is_none())
  {
    auto e = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(embeddings);
    if (!e || e.ndim() != 2 || e.shape(0) != n)
      throw py::value_error("embeddings must have shape (N, D)");
    const py::ssize_t dim = e.shape(1);
    for (py::ssize_t i = 0; i < n; ++i)
      batch.detections[static_cast<std::size_t>(i)].embedding.assign(e.data(i, 0), e.data(i, 0) + dim);
  }
  if (!indices.is_none())
  {
    const auto idx = indices.cast<std::vector<int64_t>>();
    if (static_cast<py::ssize_t>(idx.size()) != n)
      throw py::value_error("indices must have length N");
    for (py::ssize_t i = 0; i < n; ++i)
      batch.detections[static_cast<std::size_t>(i)].index = idx[static_cast<std::size_t>(i)];
  }
  return batch;
}

py::array_t<double> historyArray(const TrackState& s)
{
  py::array_t<double> out({static_cast<py::ssize_t>(s.history.size()), static_cast<py::ssize_t>(3)});
  auto o = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < s.history.size(); ++i)
    for (int k = 0; k < 3; ++k)
      o(static_cast<py::ssize_t>(i), k) = s.history[i](k);
  return out;
}
}  // namespace

PYBIND11_MODULE(_tracking_core, m)
{
  m.doc() = "ROS-free global tracker core (C++/Eigen DeepSORT in the map frame).";

  py::enum_<TrackStatus>(m, "TrackStatus")
      .value("TENTATIVE", TrackStatus::Tentative)
      .value("CONFIRMED", TrackStatus::Confirmed)
      .value("COASTING", TrackStatus::Coasting)
      .value("DELETED", TrackStatus::Deleted);
  py::enum_<SecondStageMetric>(m, "SecondStageMetric")
      .value("EUCLIDEAN", SecondStageMetric::Euclidean)
      .value("MAHALANOBIS", SecondStageMetric::Mahalanobis);
  py::enum_<AssociationOutcome>(m, "AssociationOutcome")
      .value("MATCHED", AssociationOutcome::Matched)
      .value("NEW_TRACK", AssociationOutcome::NewTrack)
      .value("DUPLICATE", AssociationOutcome::Duplicate)
      .value("INVALID", AssociationOutcome::Invalid)
      .value("LOW_SCORE", AssociationOutcome::LowScore);

  py::class_<CameraView>(m, "CameraView", "What one camera could see (see camera_view.h).")
      .def(py::init([](const Eigen::Matrix4d& camera_to_frame, double fx, double fy, double cx, double cy, int width,
                       int height, double min_range, double max_range) {
             CameraView v;
             v.valid = true;
             v.camera_to_frame.matrix() = camera_to_frame;
             v.fx = fx;
             v.fy = fy;
             v.cx = cx;
             v.cy = cy;
             v.width = width;
             v.height = height;
             v.min_range = min_range;
             v.max_range = max_range;
             return v;
           }),
           py::arg("camera_to_frame"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"), py::arg("width"),
           py::arg("height"), py::arg("min_range") = 0.1,
           py::arg("max_range") = std::numeric_limits<double>::infinity(),
           "camera_to_frame: 4x4 pose of the optical frame (z forward, x right, y down) in the tracking frame.")
      .def(py::init<>())
      .def_readwrite("valid", &CameraView::valid)
      .def_property(
          "camera_to_frame", [](const CameraView& v) { return Eigen::Matrix4d(v.camera_to_frame.matrix()); },
          [](CameraView& v, const Eigen::Matrix4d& m) { v.camera_to_frame.matrix() = m; })
      .def_readwrite("fx", &CameraView::fx)
      .def_readwrite("fy", &CameraView::fy)
      .def_readwrite("cx", &CameraView::cx)
      .def_readwrite("cy", &CameraView::cy)
      .def_readwrite("width", &CameraView::width)
      .def_readwrite("height", &CameraView::height)
      .def_readwrite("min_range", &CameraView::min_range)
      .def_readwrite("max_range", &CameraView::max_range)
      .def("validate", &CameraView::validate)
      .def("sees", &CameraView::sees, py::arg("point"), py::arg("margin_fraction") = 0.05)
      .def(py::pickle(
          [](const CameraView& v) {
            return py::make_tuple(v.valid, Eigen::Matrix4d(v.camera_to_frame.matrix()), v.fx, v.fy, v.cx, v.cy,
                                  v.width, v.height, v.min_range, v.max_range);
          },
          [](const py::tuple& t) {
            CameraView v;
            v.valid = t[0].cast<bool>();
            v.camera_to_frame.matrix() = t[1].cast<Eigen::Matrix4d>();
            v.fx = t[2].cast<double>();
            v.fy = t[3].cast<double>();
            v.cx = t[4].cast<double>();
            v.cy = t[5].cast<double>();
            v.width = t[6].cast<int>();
            v.height = t[7].cast<int>();
            v.min_range = t[8].cast<double>();
            v.max_range = t[9].cast<double>();
            return v;
          }));

  py::class_<Detection>(m, "Detection", "One detection in the tracking frame (see detection.h).")
      .def(py::init([](const Eigen::Vector3d& position, const py::object& covariance, const std::string& label,
                       const std::vector<float>& embedding, const py::object& yaw, double yaw_variance,
                       int64_t index, float score) {
             Detection d;
             d.position = position;
             if (!covariance.is_none())
               d.covariance = covariance.cast<Eigen::Matrix3d>();
             d.label = label;
             d.embedding = embedding;
             if (!yaw.is_none())
             {
               d.has_yaw = true;
               d.yaw = yaw.cast<double>();
             }
             d.yaw_variance = yaw_variance;
             d.index = index;
             d.score = score;
             return d;
           }),
           py::arg("position"), py::arg("covariance") = py::none(), py::arg("label") = "person",
           py::arg("embedding") = std::vector<float>(), py::arg("yaw") = py::none(),
           py::arg("yaw_variance") = 0.0, py::arg("index") = -1, py::arg("score") = 1.0f)
      .def_readwrite("stamp", &Detection::stamp)
      .def_readwrite("camera", &Detection::camera)
      .def_readwrite("detector", &Detection::detector)
      .def_readwrite("label", &Detection::label)
      .def_readwrite("score", &Detection::score)
      .def_readwrite("position", &Detection::position)
      .def_readwrite("covariance", &Detection::covariance)
      .def_readwrite("has_yaw", &Detection::has_yaw)
      .def_readwrite("yaw", &Detection::yaw)
      .def_readwrite("yaw_variance", &Detection::yaw_variance)
      .def_readwrite("embedding", &Detection::embedding)
      .def_readwrite("index", &Detection::index);

  py::class_<DetectionBatch>(m, "DetectionBatch",
                             "Detections of one detector in one camera frame. `detections` is copied "
                             "on access: assign a whole list, do not append.")
      .def(py::init([](double stamp, const std::string& camera, const std::string& detector,
                       const std::vector<Detection>& detections, const py::object& view) {
             DetectionBatch b{stamp, camera, detector, detections, CameraView()};
             if (!view.is_none())
               b.view = view.cast<CameraView>();
             return b;
           }),
           py::arg("stamp"), py::arg("camera"), py::arg("detector") = "detector",
           py::arg("detections") = std::vector<Detection>(), py::arg("view") = py::none())
      .def_static("from_arrays", &batchFromArrays, py::arg("stamp"), py::arg("camera"), py::arg("detector"),
                  py::arg("labels"), py::arg("positions"), py::arg("covariances") = py::none(),
                  py::arg("embeddings") = py::none(), py::arg("indices") = py::none(),
                  "Batch from arrays: positions (N,3), covariances (N,3,3) or None (0.01 I), "
                  "embeddings (N,D) or None, labels a str or N str, indices default 0..N-1.")
      .def_readwrite("stamp", &DetectionBatch::stamp)
      .def_readwrite("camera", &DetectionBatch::camera)
      .def_readwrite("detector", &DetectionBatch::detector)
      .def_readwrite("detections", &DetectionBatch::detections)
      .def_readwrite("view", &DetectionBatch::view)
      .def("__len__", [](const DetectionBatch& b) { return b.detections.size(); });

  py::class_<KalmanFilterConfig>(m, "KalmanFilterConfig", "Motion model (see kalman_filter.h): TrackerConfig.kalman.")
      .def(py::init([](const py::kwargs& kwargs) { return fromKwargs<KalmanFilterConfig>(kwargs); }))
      .def_readwrite("accel_noise_xy", &KalmanFilterConfig::accel_noise_xy)
      .def_readwrite("accel_noise_z", &KalmanFilterConfig::accel_noise_z)
      .def_readwrite("initial_velocity_std_xy", &KalmanFilterConfig::initial_velocity_std_xy)
      .def_readwrite("initial_velocity_std_z", &KalmanFilterConfig::initial_velocity_std_z);

  py::class_<TrackConfig>(m, "TrackConfig", "Each track's life cycle, gallery, heading and history (see track.h): "
                                            "TrackerConfig.track.")
      .def(py::init([](const py::kwargs& kwargs) { return fromKwargs<TrackConfig>(kwargs); }))
      .def_readwrite("n_init", &TrackConfig::n_init)
      .def_readwrite("n_init_time", &TrackConfig::n_init_time)
      .def_readwrite("nn_budget", &TrackConfig::nn_budget)
      .def_readwrite("history_length", &TrackConfig::history_length)
      .def_readwrite("yaw_process_noise", &TrackConfig::yaw_process_noise)
      .def_readwrite("max_yaw_std", &TrackConfig::max_yaw_std)
      .def_readwrite("coast_after", &TrackConfig::coast_after)
      .def_readwrite("reupdate_min_gap", &TrackConfig::reupdate_min_gap);

  py::class_<TrackerConfig>(m, "TrackerConfig",
                            "Tracker parameters (see tracker.h), the motion model in `kalman` and each track's in "
                            "`track`. Keyword arguments set fields by their parameter names, nested ones included, "
                            "e.g. TrackerConfig(n_init=2, max_age=1.5) sets track.n_init and max_age.")
      .def(py::init(&trackerConfigFromKwargs))
      .def_property_readonly_static("nested", [](const py::object&) {
        py::tuple names(sizeof(kNestedConfigs) / sizeof(kNestedConfigs[0]));
        for (std::size_t i = 0; i < names.size(); ++i)
          names[i] = py::str(kNestedConfigs[i]);
        return names;
      }, "Names of the fields that are configs of their own (their fields are parameters too).")
      .def_readwrite("kalman", &TrackerConfig::kalman)
      .def_readwrite("track", &TrackerConfig::track)
      .def_readwrite("measurement_noise_floor", &TrackerConfig::measurement_noise_floor)
      .def_readwrite("unknown_variance", &TrackerConfig::unknown_variance)
      .def_readwrite("yaw_measurement_std", &TrackerConfig::yaw_measurement_std)
      .def_readwrite("gating_threshold", &TrackerConfig::gating_threshold)
      .def_readwrite("max_cosine_distance", &TrackerConfig::max_cosine_distance)
      .def_readwrite("embedding_dim", &TrackerConfig::embedding_dim)
      .def_readwrite("cascade_step", &TrackerConfig::cascade_step)
      .def_readwrite("second_stage_metric", &TrackerConfig::second_stage_metric)
      .def_readwrite("max_euclidean_distance", &TrackerConfig::max_euclidean_distance)
      .def_readwrite("second_stage_gating_threshold", &TrackerConfig::second_stage_gating_threshold)
      .def_readwrite("second_stage_max_cosine_distance", &TrackerConfig::second_stage_max_cosine_distance)
      .def_readwrite("second_stage_appearance_weight", &TrackerConfig::second_stage_appearance_weight)
      .def_readwrite("max_age", &TrackerConfig::max_age)
      .def_readwrite("new_track_min_score", &TrackerConfig::new_track_min_score)
      .def_readwrite("in_view_miss_aging", &TrackerConfig::in_view_miss_aging)
      .def_readwrite("reid_max_age", &TrackerConfig::reid_max_age)
      .def_readwrite("reid_max_cosine_distance", &TrackerConfig::reid_max_cosine_distance)
      .def_readwrite("reid_max_speed", &TrackerConfig::reid_max_speed)
      .def_readwrite("recovery_max_distance", &TrackerConfig::recovery_max_distance)
      .def_readwrite("occluded_coast_after", &TrackerConfig::occluded_coast_after)
      .def_readwrite("duplicate_time_window", &TrackerConfig::duplicate_time_window)
      .def_readwrite("duplicate_distance", &TrackerConfig::duplicate_distance)
      .def_readwrite("same_source_duplicate_distance", &TrackerConfig::same_source_duplicate_distance)
      .def_readwrite("same_source_duplicate_max_cosine_distance",
                     &TrackerConfig::same_source_duplicate_max_cosine_distance)
      .def_readwrite("reorder_latency", &TrackerConfig::reorder_latency)
      .def_readwrite("max_buffered_batches", &TrackerConfig::max_buffered_batches)
      .def("validate", &TrackerConfig::validate, "Empty string when valid, else the first bad key.");

  py::class_<TrackState>(m, "TrackState", "State of one track at `stamp` (see track.h).")
      .def_readonly("id", &TrackState::id)
      .def_readonly("label", &TrackState::label)
      .def_readonly("status", &TrackState::status)
      .def_property_readonly("confirmed", [](const TrackState& s) { return s.status == TrackStatus::Confirmed; })
      .def_readonly("stamp", &TrackState::stamp)
      .def_readonly("position", &TrackState::position)
      .def_readonly("velocity", &TrackState::velocity)
      .def_readonly("covariance", &TrackState::covariance)
      .def_readonly("has_orientation", &TrackState::has_orientation)
      .def_readonly("yaw", &TrackState::yaw)
      .def_readonly("yaw_variance", &TrackState::yaw_variance)
      .def_readonly("hits", &TrackState::hits)
      .def_readonly("age", &TrackState::age)
      .def_readonly("time_since_update", &TrackState::time_since_update)
      .def_readonly("last_camera", &TrackState::last_camera)
      .def_readonly("last_detector", &TrackState::last_detector)
      .def_property_readonly("history", &historyArray, "(N, 3) filtered positions, oldest first")
      .def_readonly("history_stamps", &TrackState::history_stamps)
      .def("__repr__", [](const TrackState& s) {
        return "<TrackState id=" + std::to_string(s.id) + " " + s.label + " " +
               (s.status == TrackStatus::Confirmed ? "confirmed"
                : s.status == TrackStatus::Coasting ? "coasting" : "tentative") + " at (" +
               std::to_string(s.position.x()) + ", " + std::to_string(s.position.y()) + ", " +
               std::to_string(s.position.z()) + ")>";
      });

  py::class_<DetectionOutcome>(m, "DetectionOutcome")
      .def_readonly("stamp", &DetectionOutcome::stamp)
      .def_readonly("camera", &DetectionOutcome::camera)
      .def_readonly("detector", &DetectionOutcome::detector)
      .def_readonly("index", &DetectionOutcome::index)
      .def_readonly("outcome", &DetectionOutcome::outcome)
      .def_readonly("track_id", &DetectionOutcome::track_id)
      .def_readonly("reason", &DetectionOutcome::reason);

  py::class_<UpdateResult>(m, "UpdateResult")
      .def_readonly("batches_processed", &UpdateResult::batches_processed)
      .def_readonly("detections", &UpdateResult::detections)
      .def_readonly("deleted_track_ids", &UpdateResult::deleted_track_ids)
      .def_readonly("created_track_ids", &UpdateResult::created_track_ids)
      .def_readonly("reidentified", &UpdateResult::reidentified);

  py::class_<TrackerStats>(m, "TrackerStats")
      .def_readonly("batches_received", &TrackerStats::batches_received)
      .def_readonly("batches_processed", &TrackerStats::batches_processed)
      .def_readonly("batches_late", &TrackerStats::batches_late)
      .def_readonly("batches_invalid", &TrackerStats::batches_invalid)
      .def_readonly("detections_processed", &TrackerStats::detections_processed)
      .def_readonly("detections_invalid", &TrackerStats::detections_invalid)
      .def_readonly("detections_duplicate", &TrackerStats::detections_duplicate)
      .def_readonly("tracks_created", &TrackerStats::tracks_created)
      .def_readonly("tracks_confirmed", &TrackerStats::tracks_confirmed)
      .def_readonly("tracks_deleted", &TrackerStats::tracks_deleted)
      .def_readonly("tracks_reidentified", &TrackerStats::tracks_reidentified)
      .def_readonly("tracks_recovered", &TrackerStats::tracks_recovered)
      .def_readonly("detections_low_score_dropped", &TrackerStats::detections_low_score_dropped)
      .def_readonly("resets", &TrackerStats::resets);

  py::class_<Tracker>(m, "Tracker", "The global tracker (see tracker.h for the algorithm).")
      .def(py::init<const TrackerConfig&>(), py::arg("config") = TrackerConfig())
      .def("add_batch", &Tracker::addBatch, py::arg("batch"), py::call_guard<py::gil_scoped_release>(),
           "Queue a batch; False when dropped (late or non-finite stamp).")
      .def("process", &Tracker::process, py::arg("now"), py::call_guard<py::gil_scoped_release>(),
           "Process queued batches with stamp <= now - reorder_latency, in stamp order.")
      .def("update", &Tracker::update, py::arg("batch"), py::call_guard<py::gil_scoped_release>(),
           "add_batch(batch) then process(newest stamp seen).")
      .def("flush", &Tracker::flush, py::call_guard<py::gil_scoped_release>())
      .def("tracks", &Tracker::tracks, py::arg("confirmed_only") = false)
      .def("predict", &Tracker::predict, py::arg("t"), py::arg("confirmed_only") = false)
      .def("reset", &Tracker::reset)
      .def_property_readonly("stats", [](const Tracker& t) { return t.stats(); })
      .def_property_readonly("config", [](const Tracker& t) { return t.config(); })
      .def_property_readonly("last_stamp", &Tracker::lastStamp)
      .def_property_readonly("buffered_batches", &Tracker::bufferedBatches)
      .def_property_readonly("num_tracks", &Tracker::numTracks)
      .def_property_readonly("embedding_dim", &Tracker::embeddingDim);

  m.def("solve_assignment", &solveAssignment, py::arg("cost"), py::arg("max_cost"),
        "Optimal gated assignment: list of (row, col) with cost <= max_cost (see linear_assignment.h).");
}
