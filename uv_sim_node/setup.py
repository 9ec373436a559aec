from setuptools import find_packages, setup

package_name = "uv_sim_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["data/*/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uv-sim maintainers",
    maintainer_email="maintainers@uv-sim.example.org",
    description="Underwater vehicle simulator, link and batch runner.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulator = uv_sim_node.nodes.entry:simulator",
            "link = uv_sim_node.nodes.entry:link",
            "batch = uv_sim_node.tools.batch:main",
            "bag_record = uv_sim_node.nodes.entry:bag_record",
            "bag_play = uv_sim_node.nodes.entry:bag_play",
            "foxglove_view = uv_sim_node.nodes.entry:foxglove_view",
            "bag_info = uv_sim_node.tools.bag_info:main",
            "foxglove_export = uv_sim_node.tools.foxglove_export:main",
            "plot = uv_sim_node.tools.plot:main",
            "two_view = uv_sim_node.tools.two_view:main",
        ],
    },
)
