#pragma once

/*
 * Test helper: a UsbTransport that talks to the emulator's in-process DeviceModel directly (no libusb,
 * no umockdev), so KinectDevice's protocol, assembly and recovery logic run fast and deterministic.
 * Every handleEvents() call completes one "transfer" of kPacketsPerTransfer microframes per running
 * stream, unpaced. The libusb transport itself is covered by the replay tests.
 */

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "driver/emulator/device_model.h"
#include "driver/usb_transport.h"

namespace facekiosk::driver::test {

class ModelTransport : public UsbTransport
{
public:
	explicit ModelTransport(emu::DeviceModel *model) : model_(model), slot_(kIsoPacketSlotBytes) {}

	void setListener(TransportListener *listener) override { listener_ = listener; }

	int open(bool) override
	{
		close();
		std::lock_guard lock(mutex_);
		if (!model_->connected())
			return -ENODEV;
		lost_ = false;
		open_ = true;
		info_.hasMotor = !slowMotor_;
		opens++;
		return 0;
	}

	/*
	 * A motor that is missing at open() and whose finding blocks until releaseMotor(), as a device that
	 * is slow to answer: prepareMotor() (and openMotor() without a prepared handle) wait for the release.
	 */
	void makeMotorSlow() { slowMotor_ = true; }
	bool waitForMotorSearch(std::chrono::milliseconds timeout)
	{
		std::unique_lock lock(gateMutex_);
		return gateCv_.wait_for(lock, timeout, [this] { return searching_; });
	}
	void releaseMotor()
	{
		std::lock_guard lock(gateMutex_);
		released_ = true;
		gateCv_.notify_all();
	}

	int prepareMotor(bool) override
	{
		if (!slowMotor_ || info_.hasMotor || motorPrepared_)
			return 0;
		std::unique_lock lock(gateMutex_);
		searching_ = true;
		gateCv_.notify_all();
		gateCv_.wait(lock, [this] { return released_; });
		motorPrepared_ = true;
		return 0;
	}

	int openMotor(bool logErrors) override
	{
		if (info_.hasMotor)
			return 0;
		if (!slowMotor_)
			return -ENODEV;
		if (!motorPrepared_)
			(void)prepareMotor(logErrors);
		motorPrepared_ = false;
		info_.hasMotor = true;
		return 0;
	}

	void close() override
	{
		std::lock_guard lock(mutex_);
		open_ = false;
		running_[0] = running_[1] = false;
	}

	const TransportDeviceInfo &info() const override { return info_; }

	int control(UsbFunction function, uint8_t requestType, uint8_t request, uint16_t value, uint16_t index,
		    std::span<uint8_t> data, unsigned) override
	{
		std::unique_lock lock(mutex_);
		if (!open_ || lost_)
			return -ENODEV;
		const emu::SetupPacket setup{requestType, request, value, index, uint16_t(data.size())};
		const int ret = model_->control(function == UsbFunction::Camera ? emu::Function::Camera
										 : emu::Function::Motor,
						setup, data);
		if (ret == -ENODEV) {
			lock.unlock();
			markLost();
		}
		return ret;
	}

	int startIso(StreamType stream) override
	{
		std::lock_guard lock(mutex_);
		if (!open_ || lost_)
			return -ENODEV;
		running_[size_t(stream)] = true;
		return 0;
	}

	void stopIso(StreamType stream) override
	{
		std::lock_guard lock(mutex_);
		running_[size_t(stream)] = false;
	}

	IsoStats isoStats(StreamType) const override { return {}; }

	int handleEvents(int timeoutMs) override
	{
		std::unique_lock lock(mutex_);
		if (lost_ || !open_) {
			const auto due = model_->replugDue();
			if (!model_->connected() && due && emu::Clock::now() >= *due) {
				model_->replug();
				lock.unlock();
				if (listener_)
					listener_->onDeviceArrived();
				return 0;
			}
			lock.unlock();
			std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeoutMs, 5)));
			return 0;
		}
		bool any = false;
		for (size_t s = 0; s < kNumStreams; s++) {
			if (!running_[s])
				continue;
			any = true;
			const uint8_t ep = s == size_t(StreamType::Depth) ? kDepthEndpoint : kVideoEndpoint;
			for (int i = 0; i < kPacketsPerTransfer; i++) {
				const int n = model_->isoPacket(ep, slot_);
				if (n == -ENODEV) {
					lock.unlock();
					markLost();
					return 0;
				}
				if (n >= 0 && listener_)
					listener_->onIsoPacket(StreamType(s), std::span<const uint8_t>(slot_.data(), size_t(n)));
			}
			if (listener_)
				listener_->onTransferDone(StreamType(s));
		}
		if (!any) {
			lock.unlock();
			std::this_thread::sleep_for(std::chrono::milliseconds(1));
		}
		return 0;
	}

	void interrupt() override {}

	std::atomic<int> opens{0};

private:
	void markLost()
	{
		if (!lost_.exchange(true) && listener_)
			listener_->onDeviceLost();
	}

	emu::DeviceModel *model_;
	TransportListener *listener_ = nullptr;
	std::mutex mutex_;
	std::atomic<bool> lost_{false};
	bool open_ = false;
	bool running_[kNumStreams] = {};
	std::vector<uint8_t> slot_;
	TransportDeviceInfo info_;
	bool slowMotor_ = false, motorPrepared_ = false;
	std::mutex gateMutex_;
	std::condition_variable gateCv_;
	bool searching_ = false, released_ = false;
};

} /* namespace facekiosk::driver::test */
