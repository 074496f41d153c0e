# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
A small socketcand server on 127.0.0.1 that bridges TCP clients to an in-process CAN bus.

It speaks the part of the socketcand protocol python-can's ``socketcand`` interface uses: the
server greets with ``< hi >``; ``< open CHANNEL >`` and ``< rawmode >`` are answered ``< ok >``
(each reply in its own write); clients send ``< send ID DLC b0 b1 ... >`` and receive
``< frame ID SEC.USEC HEXDATA >``. Frames from a client go onto the bus and to the other
clients; frames on the bus go to every client. It lets ``leg_driver`` and ``sim_hardware`` run
as separate processes where there is no vcan. It binds to loopback only.
"""

import logging
import socket
import threading
import time

import can
from hexapod_compliance.hardware.bus import InProcessBus

LOG = logging.getLogger(__name__)
LOOPBACK = '127.0.0.1'
RAWMODE_SETTLE_S = 0.05
MAX_FRAMES_PER_WRITE = 64
"""Frames sent to the clients in one write at most (about 2.5 kB of text)."""


def parse_send(text):
    """Parse ``< send ID DLC b0 ... >`` into a :class:`can.Message`; ValueError if malformed."""
    parts = text.strip('<> ').split()
    if len(parts) < 3 or parts[0] != 'send':
        raise ValueError(f'not a send command: {text!r}')
    identifier, length = parts[1], int(parts[2], 16)
    data = bytes(int(b, 16) for b in parts[3:])
    if length > 8:
        raise ValueError(f'DLC {length} is more than a classic frame holds (8): {text!r}')
    if length != len(data):
        raise ValueError(f'DLC {length} does not match {len(data)} data bytes: {text!r}')
    return can.Message(arbitration_id=int(identifier, 16), data=data,
                       is_extended_id=len(identifier) > 3)


def format_frame(message):
    """Format a :class:`can.Message` as ``< frame ID SEC.USEC HEXDATA >``."""
    identifier = f'{message.arbitration_id:08X}' if message.is_extended_id \
        else f'{message.arbitration_id:03X}'
    stamp = message.timestamp or time.time()
    return f'< frame {identifier} {stamp:.6f} {bytes(message.data).hex().upper()} >'


class SocketcandServer:
    """
    Serve ``bus_channel`` (a python-can virtual channel) to socketcand clients.

    Parameters
    ----------
    bus_channel : str
        The virtual bus channel the simulated boards are on.
    port : int
        TCP port on 127.0.0.1; 0 picks a free one (see :attr:`port`).

    """

    def __init__(self, bus_channel, port=0, host=LOOPBACK):
        if host not in (LOOPBACK, 'localhost'):
            raise ValueError('the socketcand server binds to loopback only')
        self.bus = InProcessBus(channel=bus_channel)
        self.listener = socket.create_server((LOOPBACK, port))
        self.port = self.listener.getsockname()[1]
        self.clients = []
        self.connections = set()      # every client, in raw mode or still in its handshake
        self.lock = threading.Lock()
        self.running = True
        self.frames_from_clients = 0
        self.malformed = 0
        self.threads = [threading.Thread(target=self._accept, args=(self.listener,),
                                         daemon=True),
                        threading.Thread(target=self._bus_to_clients, daemon=True)]
        for thread in self.threads:
            thread.start()

    def interrupt(self, seconds):
        """
        Go away for ``seconds``, as a lost bus does: drop every client and refuse new ones.

        Then listen again on the same port (a client reconnects as to a restarted server).
        """
        with self.lock:
            connections, self.connections, self.clients = self.connections, set(), []
            listener, self.listener = self.listener, None
        self._stop_listening(listener)
        self._drop(connections)
        timer = threading.Timer(seconds, self._listen_again)
        timer.daemon = True
        timer.start()

    def _listen_again(self):
        if not self.running:
            return
        listener = socket.create_server((LOOPBACK, self.port))
        with self.lock:
            self.listener = listener
        thread = threading.Thread(target=self._accept, args=(listener,), daemon=True)
        self.threads.append(thread)
        thread.start()

    @staticmethod
    def _stop_listening(listener):
        """Close the listener; shut down first, or a thread blocked in accept keeps it bound."""
        try:
            listener.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        listener.close()

    @staticmethod
    def _drop(clients):
        for client in clients:
            try:
                client.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            client.close()

    def _accept(self, listener):
        while self.running:
            try:
                connection, _ = listener.accept()
            except OSError:
                return
            connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            threading.Thread(target=self._serve, args=(connection,), daemon=True).start()

    def _serve(self, connection):
        raw = False
        with self.lock:
            self.connections.add(connection)
        try:
            connection.sendall(b'< hi >')
            buffer = ''
            while self.running:
                chunk = connection.recv(4096)
                if not chunk:
                    break
                buffer += chunk.decode('ascii', errors='replace')
                while '>' in buffer:
                    start = buffer.find('<')
                    end = buffer.find('>')
                    command, buffer = buffer[max(start, 0):end + 1], buffer[end + 1:]
                    raw = self._handle(connection, command, raw)
        except OSError:
            pass
        finally:
            with self.lock:
                if connection in self.clients:
                    self.clients.remove(connection)
                self.connections.discard(connection)
            connection.close()

    def _handle(self, connection, command, raw):
        words = command.strip('<> ').split()
        if not words:
            return raw
        if words[0] == 'open':
            connection.sendall(b'< ok >')
        elif words[0] == 'rawmode':
            connection.sendall(b'< ok >')
            # python-can's client wants the '< ok >' alone in one read: frames only after it
            # had the time to read it (on a busy bus the next frame follows within a ms).
            time.sleep(RAWMODE_SETTLE_S)
            with self.lock:
                if connection not in self.connections:       # dropped while it settled
                    return False
                self.clients.append(connection)
            return True
        elif words[0] == 'send' and raw:
            try:
                message = parse_send(command)
            except ValueError as error:
                self.malformed += 1
                LOG.debug('malformed frame from a client: %s', error)
                return raw
            self.frames_from_clients += 1
            self.bus.send(message)
            self._broadcast(format_frame(message), exclude=connection)
        return raw

    def _broadcast(self, text, exclude=None):
        payload = text.encode('ascii')
        with self.lock:
            clients = [c for c in self.clients if c is not exclude]
        for client in clients:
            try:
                client.sendall(payload)
            except OSError:
                with self.lock:
                    if client in self.clients:
                        self.clients.remove(client)

    def _bus_to_clients(self):
        """
        Send the bus's frames to every client, all that are waiting in one write.

        A step of the hexapod's simulation puts some 30 frames on the bus at once; one write a
        frame cost this thread a system call and a turn of the GIL each, beside the physics.
        """
        while self.running:
            message = self.bus.recv(timeout=0.05)
            if message is None:
                continue
            frames = [format_frame(message)]
            while len(frames) < MAX_FRAMES_PER_WRITE:
                message = self.bus.recv(timeout=0.0)
                if message is None:
                    break
                frames.append(format_frame(message))
            self._broadcast(''.join(frames))

    def close(self):
        """Stop serving: close every client connection, the listener and the bus."""
        self.running = False
        with self.lock:
            connections, self.connections, self.clients = self.connections, set(), []
            listener = self.listener
        self._drop(connections)
        if listener is not None:
            self._stop_listening(listener)
        for thread in self.threads:
            thread.join(timeout=1.0)
        self.bus.shutdown()
