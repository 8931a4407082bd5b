/*
 * SPDX-License-Identifier: GPL-2.0-only
 *
 * The measurement of a run: every UDP datagram a UE sends is followed to the
 * UAV's sink or to the queue or MAC that discards it, and what happens during
 * the measurement window is counted per UE.
 */
#ifndef VTOPA_TRAFFIC_LEDGER_H
#define VTOPA_TRAFFIC_LEDGER_H

#include "ns3/address.h"
#include "ns3/ipv4-header.h"
#include "ns3/nstime.h"
#include "ns3/packet.h"
#include "ns3/queue-item.h"
#include "ns3/wifi-mac.h"
#include "ns3/wifi-mpdu.h"

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

namespace ns3
{
namespace vtopa
{

/// What one UE's traffic did during the measurement window.
struct UeCounters
{
    uint64_t txPackets = 0;  //!< datagrams its application sent
    uint64_t rxPackets = 0;  //!< datagrams the UAV's sink received, whenever sent
    uint64_t rxBytes = 0;    //!< their application payload
    uint64_t queueDrops = 0; //!< discarded by the queue disc or the Wi-Fi MAC queue
    uint64_t macDrops = 0;   //!< discarded by the MAC: retry limit, old BA sequence, no association
    uint64_t arpDrops = 0;   //!< discarded by ARP: the UAV's address never resolved
    std::vector<double> delaysS; //!< one-way delay of each received datagram
};

/// Delay statistics of a set of received datagrams; unset when there are none.
struct DelayStats
{
    std::optional<double> meanMs;
    std::optional<double> p50Ms;
    std::optional<double> p95Ms;
};

/**
 * \brief Follows the UEs' datagrams by packet uid from the sender's IP layer
 * to the UAV's sink or to the first place that discards them.
 *
 * Only events inside [start, end] are counted. A drop counts once, for the
 * UE whose datagram it was; drops of other packets (ARP, management frames)
 * are ignored because their uids were never sent by a UE.
 */
class TrafficLedger
{
  public:
    /**
     * \param nUes the number of sending UEs
     * \param start the start of the measurement window
     * \param end the end of the measurement window
     */
    TrafficLedger(std::size_t nUes, Time start, Time end);

    /// Ipv4L3Protocol "SendOutgoing" of UE \p ue's node.
    void NotifySent(std::size_t ue, const Ipv4Header& header, Ptr<const Packet> packet, uint32_t ifIndex);
    /// PacketSink "Rx" of UE \p ue's sink; reads the sender's SeqTsHeader.
    void NotifyReceived(std::size_t ue, Ptr<const Packet> packet, const Address& from);
    /// QueueDisc "Drop" of the root queue disc (child queue discs report through it).
    void NotifyQueueDiscDrop(Ptr<const QueueDiscItem> item);
    /// WifiMac "DroppedMpdu": failed enqueue and lifetime expiry are queue drops, the rest MAC drops.
    void NotifyMpduDrop(WifiMacDropReason reason, Ptr<const WifiMpdu> mpdu);
    /// WifiMac "MacTxDrop": the STA is not associated.
    void NotifyMacTxDrop(Ptr<const Packet> packet);
    /// ArpL3Protocol and ArpCache "Drop".
    void NotifyArpDrop(Ptr<const Packet> packet);

    /// \return the counters of UE \p ue
    const UeCounters& Get(std::size_t ue) const;

    /**
     * \param delaysS delays in seconds, in any order (sorted in place)
     * \return mean, median and 95th percentile in ms (linear interpolation
     *         between order statistics, as numpy's default)
     */
    static DelayStats Summarise(std::vector<double>& delaysS);

  private:
    enum class DropKind
    {
        QUEUE,
        MAC,
        ARP
    };

    bool InWindow() const;
    void Drop(DropKind kind, Ptr<const Packet> packet);

    Time m_start;
    Time m_end;
    std::vector<UeCounters> m_ues;
    std::unordered_map<uint64_t, std::size_t> m_inFlight; //!< packet uid -> UE index
};

} // namespace vtopa
} // namespace ns3

#endif /* VTOPA_TRAFFIC_LEDGER_H */
