"""Unit conversions.  Inside hesbus everything is SI; units appear only in the
names of file keys and output columns (``speed_kmh``, ``torque_nm``)."""

import math

KMH_PER_MPS = 3.6
RPM_PER_RAD_S = 30.0 / math.pi
RAD_S_PER_RPM = math.pi / 30.0
J_PER_KWH = 3.6e6
PA_PER_BAR = 1.0e5


def kmh_to_mps(v):
    return v / KMH_PER_MPS


def mps_to_kmh(v):
    return v * KMH_PER_MPS


def rpm_to_rad_s(n):
    return n * RAD_S_PER_RPM


def rad_s_to_rpm(w):
    return w * RPM_PER_RAD_S
