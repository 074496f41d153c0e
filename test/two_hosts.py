# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Two hosts on this machine: network namespaces joined by a veth pair, made and removed here.

Each host reaches the other at one address inside the namespaces and nothing else; DDS finds
its peer through ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` plus ``ROS_STATIC_PEERS`` naming
the other host (unicast, nothing multicast). Needs root and ``ip`` (iproute2).
"""

import json
import os
import random
import shutil
import signal
import subprocess

from hexapod_compliance.dds_environment import local_environment


def available():
    """Return None when namespaces can be made here, else why not."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if shutil.which('ip') is None:
        return 'no ip (iproute2) command'
    return None


class TwoHosts:
    """The robot and the station: ``host`` is ``'robot'`` or ``'station'``."""

    def __init__(self):
        tag = f'{os.getpid() % 10000}{random.randint(0, 99)}'
        subnet = f'10.{random.randint(200, 250)}.{random.randint(0, 255)}'
        self.namespaces = {'robot': f'hcr{tag}', 'station': f'hcs{tag}'}
        self.devices = {'robot': f'hcr{tag}v', 'station': f'hcs{tag}v'}
        self.addresses = {'robot': f'{subnet}.1', 'station': f'{subnet}.2'}
        self.processes = []

    def __enter__(self):
        robot, station = self.namespaces['robot'], self.namespaces['station']
        try:
            for name in (robot, station):
                self._ip('netns', 'add', name)
            self._ip('link', 'add', self.devices['robot'], 'type', 'veth', 'peer', 'name',
                     self.devices['station'])
            for host in ('robot', 'station'):
                namespace, device = self.namespaces[host], self.devices[host]
                self._ip('link', 'set', device, 'netns', namespace)
                self._ip('-n', namespace, 'addr', 'add', f'{self.addresses[host]}/24', 'dev',
                         device)
                # IPv4 only: IPv6's neighbour discovery would be multicast of the kernel's own.
                subprocess.run(['ip', 'netns', 'exec', namespace, 'sysctl', '-qw',
                                f'net.ipv6.conf.{device}.disable_ipv6=1'], check=True,
                               capture_output=True)
                self._ip('-n', namespace, 'link', 'set', 'lo', 'up')
                self._ip('-n', namespace, 'link', 'set', device, 'up')
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *_):
        for process in self.processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
        for process in self.processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
        for namespace in self.namespaces.values():
            subprocess.run(['ip', 'netns', 'del', namespace], capture_output=True)

    @staticmethod
    def _ip(*arguments):
        subprocess.run(['ip', *arguments], check=True, capture_output=True, text=True)

    def environment(self, host, **extra):
        """Return the environment of a process on ``host``: its peer named, discovery local."""
        peer = 'station' if host == 'robot' else 'robot'
        return local_environment(ROS_STATIC_PEERS=self.addresses[peer], **extra)

    def start(self, host, command, output, stdin=None):
        """Start ``command`` on ``host`` in a process group of its own, output to ``output``."""
        process = subprocess.Popen(['ip', 'netns', 'exec', self.namespaces[host], *command],
                                   stdin=stdin, stdout=output, stderr=subprocess.STDOUT,
                                   env=self.environment(host), process_group=0)
        self.processes.append(process)
        return process

    def multicast_received(self):
        """Return ``{host: multicast frames its end of the link received}``."""
        counts = {}
        for host in ('robot', 'station'):
            shown = subprocess.run(['ip', '-n', self.namespaces[host], '-s', '-j', 'link', 'show',
                                    'dev', self.devices[host]], check=True, capture_output=True,
                                   text=True).stdout
            counts[host] = json.loads(shown)[0]['stats64']['rx']['multicast']
        return counts

    def throttle(self, rate, latency='400ms', burst='4kb'):
        """Shape both ends' sending with ``tbf`` at ``rate`` (e.g. ``'64kbit'``); None: stop."""
        for host in ('robot', 'station'):
            namespace, device = self.namespaces[host], self.devices[host]
            if rate is None:
                subprocess.run(['ip', 'netns', 'exec', namespace, 'tc', 'qdisc', 'del', 'dev',
                                device, 'root'], check=True, capture_output=True)
            else:
                subprocess.run(['ip', 'netns', 'exec', namespace, 'tc', 'qdisc', 'replace',
                                'dev', device, 'root', 'tbf', 'rate', rate, 'burst', burst,
                                'latency', latency], check=True, capture_output=True)

    def link(self, up):
        """Take the station's end of the link down, or bring it up again."""
        self._ip('-n', self.namespaces['station'], 'link', 'set', self.devices['station'],
                 'up' if up else 'down')
