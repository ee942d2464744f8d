#!/usr/bin/python3
"""A TCP relay that delays what it forwards: a stand-in for netem's delay and jitter where the
kernel has no sch_netem.

    link_relay.py LISTEN_HOST:PORT TARGET_HOST:PORT

Every connection accepted on LISTEN is forwarded to TARGET, both ways. Each chunk read is sent on
after a delay drawn uniformly from [low, high] ms, in order (a chunk never overtakes the one before
it, as on a real link). The delay starts at 0; a line "LOW HIGH" on standard input sets it (ms).
The relay ends when its standard input closes.
"""
import asyncio
import random
import sys

delay = [0.0, 0.0]  # ms


def parse(text):
    host, port = text.rsplit(":", 1)
    return host, int(port)


async def pump(reader, writer):
    loop = asyncio.get_running_loop()
    queue = asyncio.Queue()
    last = [0.0]

    async def send():
        while True:
            due, data = await queue.get()
            if data is None:
                break
            wait = due - loop.time()
            if wait > 0:
                await asyncio.sleep(wait)
            writer.write(data)
            await writer.drain()

    sender = asyncio.ensure_future(send())
    try:
        while True:
            data = await reader.read(65536)
            if not data:
                break
            due = loop.time() + random.uniform(delay[0], delay[1]) * 1e-3
            last[0] = max(last[0], due)  # in order: never before the chunk ahead of it
            queue.put_nowait((last[0], data))
    except (ConnectionError, OSError):
        pass
    queue.put_nowait((0, None))
    try:
        await sender
    except (ConnectionError, OSError):
        pass
    writer.close()


async def serve(target, client_reader, client_writer):
    try:
        up_reader, up_writer = await asyncio.open_connection(*target)
    except OSError:
        client_writer.close()
        return
    await asyncio.gather(pump(client_reader, up_writer), pump(up_reader, client_writer))


async def control():
    loop = asyncio.get_running_loop()
    while True:
        line = await loop.run_in_executor(None, sys.stdin.readline)
        if not line:
            return
        low, high = (float(v) for v in line.split())
        delay[0], delay[1] = low, high


async def main():
    listen, target = parse(sys.argv[1]), parse(sys.argv[2])
    server = await asyncio.start_server(
        lambda r, w: serve(target, r, w), listen[0], listen[1], reuse_address=True)
    async with server:
        await control()


if __name__ == "__main__":
    asyncio.run(main())
