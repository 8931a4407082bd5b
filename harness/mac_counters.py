"""Per-station MAC counters of one run spec, from ns-3 itself: why a run carries less
than the airtime model predicts.

The scenario program reports what arrived; this looks at how the channel was used.
It builds the spec's network in process (the co-simulation's library, through
cppyy), connects to ns-3's Wi-Fi trace sources and counts, per node, from
``--from`` seconds (default: the spec's warm-up) to the end:

* ``data_psdus`` and ``mpdus_per_psdu``: QoS data PSDUs sent and their mean MPDU count
  (a full A-MPDU of 1 500-byte packets holds 44);
* ``bar_psdus``: BlockAckRequests.  ns-3 sends one in a channel access of its own
  after every missed BlockAck (``QosTxop::UseExplicitBarAfterMissedBlockAck``), so a
  collision costs two accesses, not one;
* ``other_psdus``: every other frame (the UAV's BlockAcks, beacons, management);
* ``response_timeouts``: PSDUs whose response never came (collisions, mostly);
* ``dropped_*``: MPDUs the MAC discarded, by ns-3's reason (lifetime: older than the
  MAC queue's MaxDelay; retry limit; old: outside the BlockAck window);

and, at the (first) UAV, the receptions its PHY abandoned, by reason.

The in-process network draws its random streams like the co-simulation does, so
the numbers match a ``vtopa-scenario`` run of the same spec statistically, not bit
for bit.  Run: ``python -m harness.mac_counters SPEC [--from S] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

_COUNTERS = r"""
namespace vtopa_mac_counters {
using namespace ns3;
struct Station {
    uint64_t data = 0, mpdus = 0, bar = 0, other = 0, timeouts = 0;
    uint64_t dropEnqueue = 0, dropLifetime = 0, dropRetry = 0, dropOld = 0;
};
std::map<uint32_t, Station> stations;
std::map<std::string, uint64_t> rxFailures;
double fromS = 0.0;

uint32_t NodeOf(const std::string& context) {
    auto a = context.find("/NodeList/") + 10;
    return std::stoul(context.substr(a, context.find('/', a) - a));
}
bool Counting() { return Simulator::Now().GetSeconds() >= fromS; }

void TxPsdu(std::string context, WifiConstPsduMap psdus, WifiTxVector, double) {
    if (!Counting()) return;
    Station& s = stations[NodeOf(context)];
    for (const auto& p : psdus) {
        const WifiMacHeader& h = p.second->GetHeader(0);
        if (h.IsQosData()) { s.data++; s.mpdus += p.second->GetNMpdus(); }
        else if (h.IsBlockAckReq()) { s.bar++; }
        else { s.other++; }
    }
}
void Timeout(std::string context, uint8_t, Ptr<const WifiPsdu>, const WifiTxVector&) {
    if (Counting()) stations[NodeOf(context)].timeouts++;
}
void Dropped(std::string context, WifiMacDropReason reason, Ptr<const WifiMpdu>) {
    if (!Counting()) return;
    Station& s = stations[NodeOf(context)];
    switch (reason) {
        case WIFI_MAC_DROP_FAILED_ENQUEUE: s.dropEnqueue++; break;
        case WIFI_MAC_DROP_EXPIRED_LIFETIME: s.dropLifetime++; break;
        case WIFI_MAC_DROP_REACHED_RETRY_LIMIT: s.dropRetry++; break;
        default: s.dropOld++; break;
    }
}
void RxFailure(std::string, Ptr<const Packet>, WifiPhyRxfailureReason reason) {
    if (!Counting()) return;
    std::ostringstream name;
    name << reason;
    rxFailures[name.str()]++;
}
void Connect(uint32_t uavNode) {
    const std::string dev = "/NodeList/*/DeviceList/*/$ns3::WifiNetDevice/";
    Config::Connect(dev + "Phy/PhyTxPsduBegin", MakeCallback(&TxPsdu));
    Config::Connect(dev + "Mac/PsduResponseTimeout", MakeCallback(&Timeout));
    Config::Connect(dev + "Mac/DroppedMpdu", MakeCallback(&Dropped));
    Config::Connect("/NodeList/" + std::to_string(uavNode) +
                        "/DeviceList/*/$ns3::WifiNetDevice/Phy/PhyRxDrop",
                    MakeCallback(&RxFailure));
}
}
"""


def mac_counters(spec_path: str | Path, from_s: float | None = None
                 ) -> tuple[pd.DataFrame, dict[str, int]]:
    """(one row per node: role, id and the counters above; the first UAV's PHY
    reception failures by reason) of a run spec simulated in this process."""
    from .ns3_bindings import load_vtopa_scenario

    spec_path = Path(spec_path)
    spec = json.loads(spec_path.read_text())
    load_vtopa_scenario()
    import cppyy  # noqa: PLC0415

    if not hasattr(cppyy.gbl, "vtopa_mac_counters"):
        cppyy.include("ns3/wifi-module.h")
        cppyy.cppdef(_COUNTERS)
    c = cppyy.gbl.vtopa_mac_counters
    c.stations.clear()
    c.rxFailures.clear()
    c.fromS = float(spec.get("warmup_s", 0.0) if from_s is None else from_s)
    net = cppyy.gbl.vtopa_cosim.NewScenarioNetwork(False)
    try:
        net.BuildFromFile(str(spec_path))
    except Exception as exc:  # SpecError from the C++ reader names the field
        raise ValueError(f"ns-3 refused the run spec: {exc}") from None
    uav_nodes = [int(net.GetUavDevices().Get(k).GetNode().GetId()) for k in range(net.GetNUavs())]
    ue_nodes = {int(net.GetUeDevices().Get(i).GetNode().GetId()): str(net.GetUeId(i))
                for i in range(net.GetNUes())}
    c.Connect(uav_nodes[0])
    net.RunUntil(float(spec["duration_s"]))
    rows = []
    for node, s in ((int(k), v) for k, v in c.stations):
        role = "uav" if node in uav_nodes else "ue"
        rows.append({"node": node, "role": role,
                     "id": ue_nodes.get(node, f"UAV{uav_nodes.index(node)}" if role == "uav" else "?"),
                     "data_psdus": int(s.data),
                     "mpdus_per_psdu": round(s.mpdus / s.data, 2) if s.data else 0.0,
                     "bar_psdus": int(s.bar), "other_psdus": int(s.other),
                     "response_timeouts": int(s.timeouts),
                     "dropped_lifetime": int(s.dropLifetime), "dropped_retry": int(s.dropRetry),
                     "dropped_old": int(s.dropOld), "dropped_enqueue": int(s.dropEnqueue)})
    failures = {str(k): int(v) for k, v in c.rxFailures}
    net.Dispose()
    cppyy.gbl.ns3.Simulator.Destroy()
    return pd.DataFrame(rows).sort_values("node", ignore_index=True), failures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.mac_counters",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("spec", help="a run spec (vtopa-run/1)")
    ap.add_argument("--from", dest="from_s", type=float, default=None,
                    help="count from this simulated second (default: the spec's warm-up)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args(argv)
    try:
        table, failures = mac_counters(args.spec, args.from_s)
    except (OSError, ValueError, RuntimeError) as exc:
        print(f"mac_counters: {args.spec}: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"stations": table.to_dict(orient="records"),
                          "uav_rx_failures": failures}, indent=1))
        return 0
    print(table.to_string(index=False))
    ue = table[table.role == "ue"]
    attempts = int(ue.data_psdus.sum() + ue.bar_psdus.sum())
    print(f"\nUE accesses {attempts}: data {int(ue.data_psdus.sum())}, BAR {int(ue.bar_psdus.sum())}; "
          f"no response {int(ue.response_timeouts.sum())} "
          f"({ue.response_timeouts.sum() / max(attempts, 1):.1%})")
    print("UAV reception failures: " + (", ".join(f"{k} {v}" for k, v in failures.items()) or "none"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
