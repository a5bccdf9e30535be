"""The flight logs `am sim --format ulog,mcap` writes, read by tools that
are not ours, and logs those tools write, read by `am estimate`.

* pyulog (PX4's reference ULog parser) and mcap-ros2-support (Foxglove's
  ROS 2 MCAP reader) read our files: every topic, at its rate, holds the
  sensor values of the CSV beside it, converted to PX4's frames by an
  independent implementation here (rotation matrices, not our quaternion
  products). Fails on: a swapped axis or sign, a quaternion in the wrong
  order or frame, a command not normalised to full thrust, a message
  layout another parser decodes differently from ours, a wrong rate.
* pyulog rewrites our ULog and mcap-ros2-support writes a new bag
  (zstd-compressed chunks, px4_msgs definitions with constants and
  comments, as a real bag carries them) from the same samples; `am
  estimate` reads both to the estimate it makes of our own files. Fails
  on: a reader that only understands our writer.
"""

import csv
import os
import subprocess
import tempfile
import tomllib
import unittest
from pathlib import Path

import numpy as np
from mcap_ros2.reader import read_ros2_messages
from mcap_ros2.writer import Writer as McapWriter
from pyulog import ULog

ROOT = Path(__file__).resolve().parents[3]
AM = Path(os.environ.get("AM", ROOT / "target" / "release" / "am"))

SCENARIO_EXTRA = """
[noise]
q = [0.0005, 0.0005, 0.0005, 0.002, 0.002, 0.002, 0.00044, 0.00044, 0.00044, 0.00044, 0.00044, 0.00044, 0.00044, 0.00044]
v = [0.01, 0.01, 0.01, 0.005, 0.005, 0.005, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
accelerometer_density = 0.000686

[rates]
position = 100.0
attitude = 250.0
imu = 1000.0
motors = 100.0
encoders = 24.0
"""

JOINTS = ["a1", "b1", "a2", "b2", "a3", "b3", "a4", "b4"]
TENDONS = ["tau_t1", "tau_t2", "tau_t3", "tau_t4"]


def rotation(q):
    """Rotation matrix of a Hamilton quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


# ENU from NED and FLU from FRD, as matrices from the frames' definitions.
ENU_NED = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])
FLU_FRD = np.diag([1.0, -1, -1])


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {h: data[:, i] for i, h in enumerate(header)}


def am(*args):
    run = subprocess.run([str(AM), *args], capture_output=True, text=True)
    if run.returncode != 0:
        raise AssertionError(f"am {' '.join(args)} failed:\n{run.stderr}")
    return run.stderr


class FlightLogs(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not AM.exists():
            if "AM" in os.environ:  # make test-logs: the binary must be there
                raise AssertionError(f"{AM} is not built")
            raise unittest.SkipTest(f"{AM} is not built (make test builds it first)")
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = Path(cls.tmp.name)
        text = (ROOT / "scenarios" / "wall3d.toml").read_text().replace("duration = 10.0", "duration = 4.0")
        scenario = cls.dir / "flight.toml"
        scenario.write_text(text + SCENARIO_EXTRA)
        am("sim", str(scenario), "--format", "ulog,mcap", "--out", str(cls.dir))
        cls.csv = read_csv(cls.dir / "flight.csv")
        cls.params = str(cls.dir / "flight_replay.toml")
        # The full thrust the commands are normalised by, as the sim wrote it.
        scales = tomllib.loads((cls.dir / "flight_replay.toml").read_text())
        cls.full_thrust = scales["u1_thrust_scale"]
        assert all(v == cls.full_thrust for v in scales.values()), scales

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def at(self, column, t_us):
        """The CSV's value of `column` at the simulated steps t_us [us]."""
        steps = np.rint(np.asarray(t_us) / 1000.0).astype(int)
        return self.csv[column][steps]

    def test_pyulog_reads_our_ulog_in_px4_frames(self):
        log = ULog(str(self.dir / "flight.ulg"))
        self.assertEqual(log.msg_info_dict["sys_name"], "am sim")
        data = {d.name: d.data for d in log.data_list}
        lp = data["vehicle_local_position"]
        t = lp["timestamp_sample"]
        self.assertEqual(len(t), 401, "100 Hz over 4 s")
        enu = np.stack([self.at(f"{c}_measured", t) for c in "xyz"])
        ned = ENU_NED.T @ enu
        for k, c in enumerate("xyz"):
            np.testing.assert_allclose(lp[c], ned[k], atol=1e-6)
        att = data["vehicle_attitude"]
        self.assertEqual(len(att["timestamp_sample"]), 1001, "250 Hz")
        for i in range(0, len(att["timestamp_sample"]), 97):
            ts = att["timestamp_sample"][i]
            q_enu = [self.at(f"{c}_measured", [ts])[0] for c in ("qw", "qx", "qy", "qz")]
            q_ned = [att[f"q[{k}]"][i] for k in range(4)]
            # R_NED<-FRD = ENU_NED^T R_ENU<-FLU FLU_FRD
            expected = ENU_NED.T @ rotation(q_enu) @ FLU_FRD
            np.testing.assert_allclose(rotation(q_ned), expected, atol=1e-6)
        gyro = data["vehicle_angular_velocity"]
        self.assertEqual(len(gyro["timestamp_sample"]), 4001, "1 kHz")
        w = np.stack([self.at(f"{c}_measured", gyro["timestamp_sample"]) for c in ("wx", "wy", "wz")])
        for k in range(3):
            np.testing.assert_allclose(gyro[f"xyz[{k}]"], (FLU_FRD @ w)[k], atol=1e-6)
        imu = data["sensor_combined"]
        acc = np.stack([self.at(f"acc_{c}", imu["timestamp"]) for c in "xyz"])
        for k in range(3):
            np.testing.assert_allclose(imu[f"accelerometer_m_s2[{k}]"], (FLU_FRD @ acc)[k], atol=1e-5)
        motors = data["actuator_motors"]
        for i in range(4):
            np.testing.assert_allclose(motors[f"control[{i}]"] * self.full_thrust,
                                       self.at(f"u{i + 1}", motors["timestamp_sample"]), rtol=1e-6)
        arm = data["arm_joint_state"]
        self.assertIn(len(arm["timestamp_sample"]), (96, 97), "24 Hz")
        for k, j in enumerate(JOINTS):
            np.testing.assert_allclose(arm[f"position[{k}]"], self.at(f"{j}_measured", arm["timestamp_sample"]), atol=1e-6)
        params = log.initial_parameters
        self.assertEqual(params["CA_ROTOR_COUNT"], 4)
        # Published after sampling, written in publication order.
        self.assertTrue(np.all(lp["timestamp"] - lp["timestamp_sample"] == 2000))

    def test_mcap_ros2_reads_our_bag(self):
        seen = {}
        for m in read_ros2_messages(str(self.dir / "flight.mcap")):
            topic = m.channel.topic
            seen[topic] = seen.get(topic, 0) + 1
            if topic == "/fmu/out/vehicle_odometry" and seen[topic] % 37 == 1:
                msg = m.ros_msg
                enu = np.array([self.at(f"{c}_measured", [msg.timestamp_sample])[0] for c in "xyz"])
                np.testing.assert_allclose(list(msg.position), ENU_NED.T @ enu, atol=1e-6)
                self.assertEqual(msg.pose_frame, 1)
            if topic == "/joint_states" and seen[topic] % 11 == 1:
                msg = m.ros_msg
                self.assertEqual(list(msg.name), JOINTS)
                stamp = msg.header.stamp.sec * 1_000_000 + msg.header.stamp.nanosec // 1000
                np.testing.assert_allclose(list(msg.position), [self.at(f"{j}_measured", [stamp])[0] for j in JOINTS], atol=1e-12)
            if topic == "/tendon_tensions" and seen[topic] == 1:
                self.assertEqual(list(m.ros_msg.name), TENDONS)
        self.assertEqual(seen["/fmu/out/vehicle_attitude"], 1001)
        self.assertEqual(seen["/fmu/out/sensor_combined"], 4001)
        self.assertIn(seen["/joint_states"], (96, 97))

    def estimate(self, path, name):
        out = self.dir / f"{name}.csv"
        am("estimate", "--model", "spatial4", "--method", "kalman", "--input", str(path), "--params", self.params,
           "--out", str(out))
        return read_csv(out)

    def assert_same_estimate(self, a, b, atol):
        np.testing.assert_allclose(a["t"], b["t"], atol=1e-9)
        for axis in ("fx", "fy", "fz"):
            ok = np.isfinite(a[axis]) & np.isfinite(b[axis])
            self.assertGreater(ok.sum(), len(ok) - 5)
            np.testing.assert_allclose(a[axis][ok], b[axis][ok], atol=atol)

    def test_a_ulog_written_by_pyulog_estimates_as_ours(self):
        ours = self.estimate(self.dir / "flight.ulg", "ours_ulg")
        log = ULog(str(self.dir / "flight.ulg"))
        rewritten = self.dir / "pyulog.ulg"
        log.write_ulog(str(rewritten))
        theirs = self.estimate(rewritten, "pyulog_ulg")
        self.assert_same_estimate(ours, theirs, atol=0.0)

    def test_a_bag_written_by_mcap_ros2_estimates_as_ours(self):
        ours = self.estimate(self.dir / "flight.mcap", "ours_mcap")
        path = self.dir / "theirs.mcap"
        with open(path, "wb") as f:
            w = McapWriter(f)  # zstd chunks by default
            schemas = {}
            for m in read_ros2_messages(str(self.dir / "flight.mcap")):
                topic = m.channel.topic
                if topic not in schemas:
                    name = m.schema.name
                    text = m.schema.data.decode()
                    if name.startswith("px4_msgs"):
                        # As px4_msgs defines them: comments and constants besides the fields.
                        text = "# " + name + " as logged\nuint8 POSE_FRAME_NED = 1  # a constant\n" + text.replace("\n", "  # field\n", 1)
                    schemas[topic] = w.register_msgdef(name, text)
                w.write_message(topic, schemas[topic], m.ros_msg, log_time=m.log_time_ns, publish_time=m.publish_time_ns)
            w.finish()
        theirs = self.estimate(path, "mcap_ros2")
        self.assert_same_estimate(ours, theirs, atol=0.0)

    def test_a_lab_csv_in_ned_frd_and_millimetres_reads_through_a_map(self):
        """A CSV a lab exported from its own stack: other column names, NED
        positions in millimetres, the FRD-to-NED quaternion, FRD rates. With
        a map it estimates as the model-named CSV of the same samples."""
        c, names = self.csv, {}
        n = len(c["t"])
        lab = {"time_s": c["t"]}
        p_ned = ENU_NED.T @ np.stack([c[f"{a}_measured"] for a in "xyz"])
        v_ned = ENU_NED.T @ np.stack([c[f"{a}_measured"] for a in ("vx", "vy", "vz")])
        w_frd = FLU_FRD @ np.stack([c[f"{a}_measured"] for a in ("wx", "wy", "wz")])
        acc_frd = FLU_FRD @ np.stack([c[f"acc_{a}"] for a in "xyz"])
        quat = np.zeros((4, n))
        for k in range(n):
            r = ENU_NED.T @ rotation([c[f"{a}_measured"][k] for a in ("qw", "qx", "qy", "qz")]) @ FLU_FRD
            w = np.sqrt(max(0.0, 1 + np.trace(r))) / 2  # |w| > 0.5 in this flight (near level, heading east)
            quat[:, k] = [w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)]
        for i, a in enumerate("ned"):
            lab[f"pos_{a}_mm"] = p_ned[i] * 1000
            lab[f"vel_{a}"] = v_ned[i]
        for i in range(3):
            lab[f"gyro_{i}"] = w_frd[i]
            lab[f"accel_{i}"] = acc_frd[i]
        for i in range(4):
            lab[f"att_{i}"] = quat[i]
            lab[f"motor_{i}"] = c[f"u{i + 1}"] / self.full_thrust
            lab[f"tension_{i}"] = c[TENDONS[i]]
        for j in JOINTS:
            lab[f"enc_{j}"] = c[f"{j}_measured"]
            lab[f"enc_{j}_rate"] = c[f"{j}d_measured"]
        path = self.dir / "lab.csv"
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(lab.keys())
            for k in range(n):
                w.writerow([repr(float(col[k])) for col in lab.values()])
        q = lambda xs: "[" + ", ".join(f'"{x}"' for x in xs) + "]"
        common = 'topic = "csv"\ntime = "time_s"\ntime_unit = "s"\n'
        mapping = "\n".join([
            f"[position]\n{common}fields = {q(f'pos_{a}_mm' for a in 'ned')}\nframe = \"ned\"\nscale = 0.001\n",
            f"[velocity]\n{common}fields = {q(f'vel_{a}' for a in 'ned')}\nframe = \"ned\"\n",
            f"[attitude]\n{common}fields = {q(f'att_{i}' for i in range(4))}\nframe = \"frd-ned\"\n",
            f"[body_rate]\n{common}fields = {q(f'gyro_{i}' for i in range(3))}\nframe = \"frd\"\n",
            f"[accelerometer]\n{common}fields = {q(f'accel_{i}' for i in range(3))}\nframe = \"frd\"\n",
            f"[joints]\n{common}fields = {q(f'enc_{j}' for j in JOINTS)}\n",
            f"[joint_rates]\n{common}fields = {q(f'enc_{j}_rate' for j in JOINTS)}\n",
            f"[motors]\n{common}fields = {q(f'motor_{i}' for i in range(4))}\n",
            f"[tendons]\n{common}fields = {q(f'tension_{i}' for i in range(4))}\n",
        ])
        (self.dir / "lab_map.toml").write_text(mapping)
        measured = self.dir / "measured.csv"
        cols = ["t"] + [f"{a}_measured" for a in ["x", "y", "z", "qw", "qx", "qy", "qz", *JOINTS, "vx", "vy", "vz",
                                                  "wx", "wy", "wz", *[j + "d" for j in JOINTS]]]
        cols += ["acc_x", "acc_y", "acc_z", "u1", "u2", "u3", "u4", *TENDONS]
        with open(measured, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([x.replace("_measured", "") for x in cols])
            for k in range(n):
                w.writerow([repr(float(c[x][k])) for x in cols])
        out_a, out_b = self.dir / "by_names.csv", self.dir / "by_map.csv"
        am("estimate", "--model", "spatial4", "--method", "kalman", "--input", str(measured), "--out", str(out_a))
        said = am("estimate", "--model", "spatial4", "--method", "kalman", "--input", str(path), "--map",
                  str(self.dir / "lab_map.toml"), "--params", self.params, "--out", str(out_b))
        self.assertIn("CSV log, map", said)
        a, b = read_csv(out_a), read_csv(out_b)
        self.assertEqual(len(a["t"]), len(b["t"]))
        for axis in ("fx", "fy", "fz"):
            ok = np.isfinite(a[axis]) & np.isfinite(b[axis])
            self.assertGreater(ok.sum(), len(ok) - 3)
            np.testing.assert_allclose(a[axis][ok], b[axis][ok], atol=1e-6)


if __name__ == "__main__":
    unittest.main()
