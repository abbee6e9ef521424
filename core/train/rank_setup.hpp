// What each rank of a training job settles around training (core/train/trainer.hpp): its
// OpenCL device, the config (which rank 0 alone resolves), and what an error on one rank does.
#pragma once

#include <functional>
#include <string>

#include "core/train/distributed.hpp"
#include "core/train/train_config.hpp"

namespace rayonet {

// The device selector of this rank: a comma-separated list gives the local rank's entry;
// else the selector itself when set, or RAYONET_DEVICE, or with one rank the default device
// (""); else with several ranks the local rank's GPU (CPU where there is none), round robin.
std::string rank_device(const std::string& selector, const Communicator& comm);

// Rank 0 resolves the config (a resumed run's config.json need not be readable elsewhere)
// and sends it to the others; with one rank, just resolve().
TrainConfig shared_config(Communicator& comm, const std::function<TrainConfig()>& resolve);

// Runs work. With several ranks, an error on this rank ends the whole job (Communicator::
// abort) after printing it, since the other ranks would wait for this one in their next
// collective; with one rank it propagates.
void run_or_end_job(Communicator& comm, const std::function<void()>& work);

}  // namespace rayonet
