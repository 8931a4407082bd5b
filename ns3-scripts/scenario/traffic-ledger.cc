/*
 * SPDX-License-Identifier: GPL-2.0-only
 */
#include "traffic-ledger.h"

#include "ns3/log.h"
#include "ns3/seq-ts-header.h"
#include "ns3/simulator.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace ns3
{

NS_LOG_COMPONENT_DEFINE("VtopaTrafficLedger");

namespace vtopa
{

TrafficLedger::TrafficLedger(std::size_t nUes, Time start, Time end)
    : m_start(start),
      m_end(end),
      m_ues(nUes)
{
}

bool
TrafficLedger::InWindow() const
{
    Time now = Simulator::Now();
    return now >= m_start && now <= m_end;
}

void
TrafficLedger::NotifySent(std::size_t ue,
                          const Ipv4Header& /* header */,
                          Ptr<const Packet> packet,
                          uint32_t /* ifIndex */)
{
    // The uid survives the headers added below IP and the copies the channel
    // makes, so it identifies the datagram wherever it is dropped.
    m_inFlight[packet->GetUid()] = ue;
    if (InWindow())
    {
        m_ues[ue].txPackets++;
    }
}

void
TrafficLedger::NotifyReceived(std::size_t ue, Ptr<const Packet> packet, const Address& /* from */)
{
    m_inFlight.erase(packet->GetUid());
    if (!InWindow())
    {
        return;
    }
    SeqTsHeader seqTs;
    if (packet->GetSize() < seqTs.GetSerializedSize())
    {
        NS_LOG_WARN("a datagram too short for a SeqTsHeader: not counted");
        return;
    }
    packet->PeekHeader(seqTs);
    UeCounters& c = m_ues[ue];
    c.rxPackets++;
    c.rxBytes += packet->GetSize();
    c.delaysS.push_back((Simulator::Now() - seqTs.GetTs()).GetSeconds());
}

void
TrafficLedger::Drop(DropKind kind, Ptr<const Packet> packet)
{
    auto it = m_inFlight.find(packet->GetUid());
    if (it == m_inFlight.end())
    {
        return; // not a UE's datagram, or already counted
    }
    std::size_t ue = it->second;
    m_inFlight.erase(it);
    if (!InWindow())
    {
        return;
    }
    switch (kind)
    {
    case DropKind::QUEUE:
        m_ues[ue].queueDrops++;
        break;
    case DropKind::MAC:
        m_ues[ue].macDrops++;
        break;
    case DropKind::ARP:
        m_ues[ue].arpDrops++;
        break;
    }
}

void
TrafficLedger::NotifyQueueDiscDrop(Ptr<const QueueDiscItem> item)
{
    Drop(DropKind::QUEUE, item->GetPacket());
}

void
TrafficLedger::NotifyMpduDrop(WifiMacDropReason reason, Ptr<const WifiMpdu> mpdu)
{
    bool queue = reason == WIFI_MAC_DROP_FAILED_ENQUEUE || reason == WIFI_MAC_DROP_EXPIRED_LIFETIME;
    Drop(queue ? DropKind::QUEUE : DropKind::MAC, mpdu->GetPacket());
}

void
TrafficLedger::NotifyMacTxDrop(Ptr<const Packet> packet)
{
    Drop(DropKind::MAC, packet);
}

void
TrafficLedger::NotifyArpDrop(Ptr<const Packet> packet)
{
    Drop(DropKind::ARP, packet);
}

const UeCounters&
TrafficLedger::Get(std::size_t ue) const
{
    return m_ues.at(ue);
}

namespace
{

/// The q-quantile of sorted values, interpolated between order statistics.
double
Quantile(const std::vector<double>& sorted, double q)
{
    double rank = q * (sorted.size() - 1);
    std::size_t lo = static_cast<std::size_t>(std::floor(rank));
    std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    return sorted[lo] + (rank - lo) * (sorted[hi] - sorted[lo]);
}

} // namespace

DelayStats
TrafficLedger::Summarise(std::vector<double>& delaysS)
{
    DelayStats stats;
    if (delaysS.empty())
    {
        return stats; // nothing received: no delay, not a delay of 0
    }
    std::sort(delaysS.begin(), delaysS.end());
    double sum = std::accumulate(delaysS.begin(), delaysS.end(), 0.0);
    stats.meanMs = sum / delaysS.size() * 1e3;
    stats.p50Ms = Quantile(delaysS, 0.50) * 1e3;
    stats.p95Ms = Quantile(delaysS, 0.95) * 1e3;
    return stats;
}

} // namespace vtopa
} // namespace ns3
